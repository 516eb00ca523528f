"""``python -m feedplan``: the ``feedplan`` command (:func:`feedplan.cli.main`)."""

import sys

from .cli import main

sys.exit(main())
