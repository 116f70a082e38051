"""``python -m cueing ...``: the ``cueing`` command (:func:`cueing.cli.main`)."""

import sys

from cueing.cli import main

sys.exit(main())
