"""`python -m styleteleop` is the `styleteleop` command."""

import sys

from styleteleop.cli import main

sys.exit(main())
