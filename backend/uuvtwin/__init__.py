"""uuvtwin: a browser-based digital twin for the docking of an unmanned underwater vehicle."""

__version__ = "0.1.0"
