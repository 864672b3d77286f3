"""`python -m walking`: one headless walk (the command line is `cli.walk`, a front end
standing on this package)."""

import sys

from cli.walk import main

sys.exit(main())
