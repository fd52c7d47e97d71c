"""The ``spring_balance`` command line: one module per subcommand, dispatched by ``main``."""
