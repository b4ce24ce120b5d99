"""``python -m rotref.symbolic --write-verdicts | --check``."""

import sys

from . import main

if __name__ == "__main__":
    try:
        sys.exit(main())
    except ValueError as exc:
        print(f"rotref.symbolic: error: {exc}", file=sys.stderr)
        sys.exit(2)
