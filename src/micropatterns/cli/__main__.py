"""``python -m micropatterns.cli``: the command line, as the ``micropatterns`` script runs it."""

import sys

from .app import main

sys.exit(main())
