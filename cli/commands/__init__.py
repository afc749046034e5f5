"""One module per command (or command group); each defines ``register(app)``.

``robconf_cli.main`` registers every module listed in :data:`COMMANDS`, in that order
(the order of ``robconf --help``).
"""

COMMANDS = [
    "simulate",
    "inspect",
    "calibrate",
    "orientation",
    "reactions",
    "spec",
    "score",
    "roles",
    "evaluate",
    "tune",
    "io_formats",
    "batch",
    "study",
    "live",
    "replay",
    "report",
    "demo",
]
