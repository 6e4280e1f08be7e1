"""``python -m nmsk_ocp.cli``: the same as the ``nmsk`` command."""

import sys

from . import main

sys.exit(main())
