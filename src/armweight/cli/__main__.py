"""``python -m armweight.cli``."""

import sys

from armweight.cli import main

sys.exit(main())
