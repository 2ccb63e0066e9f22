"""`python -m fara_drake.cli`: the same entry point as the `fara-drake` command."""

import sys

from .main import main

sys.exit(main())
