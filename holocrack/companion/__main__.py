"""``python -m holocrack.companion``: execute the notebooks (``make figures``)."""

import sys

from .runner import main

sys.exit(main())
