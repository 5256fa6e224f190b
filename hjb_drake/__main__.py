"""``python -m hjb_drake``: the ``hjb-drake`` command."""

import sys

from hjb_drake.cli import main

if __name__ == "__main__":
    sys.exit(main())
