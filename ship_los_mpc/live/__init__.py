"""Live view of a running graph in Foxglove: the ``foxglove_server`` node's pure parts."""
