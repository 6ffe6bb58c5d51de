"""Input and output: the wire protocol and the session recordings."""
