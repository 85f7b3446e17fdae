"""
The graph runner: the node graph as separate processes (``ship-los-mpc run``).

* :mod:`.graph` -- :func:`~.graph.run_graph`: starts the executables ``ros2 run`` starts,
  watches the run with an in-process monitor node, stops the nodes and writes the log.
"""
