"""The contract shared by sim, flight and ground: messages, topics, codec, bus, time."""
__version__ = "0.1.0"
