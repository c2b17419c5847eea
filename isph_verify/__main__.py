"""``python -m isph_verify ...``: the same as the ``isph-verify`` command."""

import sys

from .cli import main

sys.exit(main())
