"""`python -m hil.cli`, the same as `shuttle-hil`."""

import sys

from hil.cli.main import main

sys.exit(main())
