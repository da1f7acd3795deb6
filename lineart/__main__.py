"""``python -m lineart``: the ``lineart`` command."""

import sys

from lineart.cli import main

sys.exit(main())
