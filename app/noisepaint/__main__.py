"""`python -m noisepaint`: the same command as `noisepaint`."""
import sys

from .cli import main

sys.exit(main())
