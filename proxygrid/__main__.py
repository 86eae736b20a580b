"""``python -m proxygrid``: the proxygrid command line."""

import sys

from .cli import main

sys.exit(main())
