"""Runtime: composition roots, nodes and the time protocol, the zenoh bus, the MCAP recorder and reader, processes."""
