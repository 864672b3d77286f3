"""`python -m walking.exercises`: list, show and check the exercises (the command line is
`cli.exercises`, a front end standing on this package)."""

import sys

from cli.exercises import main

sys.exit(main())
