"""``python -m study``: the command line."""

import sys

from study.cli import main

sys.exit(main())
