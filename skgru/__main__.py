"""``python -m skgru``: the same as the ``skgru`` command."""

import sys

from .cli import main

sys.exit(main())
