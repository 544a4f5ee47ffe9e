"""``python -m skeegvid``: the same as the ``skeegvid`` command."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
