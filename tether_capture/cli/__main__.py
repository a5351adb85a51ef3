"""``python -m tether_capture.cli`` is the ``tether-capture`` console script."""
import sys

from . import main

sys.exit(main())
