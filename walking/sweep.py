"""`python -m walking.sweep`: the stability map's command (`sweep.command`, a front end
standing on this package), under the name the docs use."""

import sys

from sweep.command import main

if __name__ == "__main__":
    sys.exit(main())
