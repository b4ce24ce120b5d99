"""``python -m rotref.symbolic --write-verdicts | --check``."""

import sys

from . import main

__all__: list[str] = []  # a script: nothing to import

if __name__ == "__main__":
    try:
        sys.exit(main())
    except ValueError as exc:
        print(f"rotref.symbolic: error: {exc}", file=sys.stderr)
        sys.exit(2)
