"""The commands of ``skgru``: each module gives ``add_parser(commands)`` and ``run(args)``."""
