"""``python -m wmr_fast.cli``: the ``wmr-fast`` command."""

import sys

from . import main

sys.exit(main())
