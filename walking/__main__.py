"""`python -m walking`: see walking.cli."""

import sys

from walking.cli import main

sys.exit(main())
