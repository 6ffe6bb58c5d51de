"""The functional core: physics, environment, control, scenarios. Pure, deterministic, seeded.

Nothing here touches files, sockets, clocks or asyncio; randomness comes from a
``numpy.random.Generator`` passed in.
"""
