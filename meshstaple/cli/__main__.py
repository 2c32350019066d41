"""``python -m meshstaple.cli``: the command line."""

import sys

from meshstaple.cli import main

sys.exit(main())
