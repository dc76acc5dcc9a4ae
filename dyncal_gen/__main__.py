"""``python -m dyncal_gen`` runs the ``dyncal`` command."""
import sys

from .cli import main

sys.exit(main())
