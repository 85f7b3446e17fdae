"""
The command line: ``ship-los-mpc`` and what its sub-commands call.

* :mod:`.cli` -- ``ship-los-mpc simulate | run | report | demo | paper | param | params |
  bench``;
* :mod:`.param_tool` -- ``ship-los-mpc param``: ``ros2 param`` through the parameter
  services.
"""
