"""``python -m modten_design.cli``: the same as the ``modten`` command."""
import sys

from . import main

sys.exit(main())
