"""``python -m usflow COMMAND ...``: the ``usflow`` command (:mod:`usflow.cli.main`)."""

import sys

from usflow.cli.main import main

sys.exit(main())
