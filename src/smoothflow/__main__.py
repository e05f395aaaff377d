"""``python -m smoothflow``: the command line (:mod:`smoothflow.cli`)."""

import sys

from .cli import main

sys.exit(main())
