"""``python -m proxygrid``: the proxygrid command line."""

import sys

from .cli.main import main

sys.exit(main())
