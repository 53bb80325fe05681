"""lighting-compare: what an empirical lighting model gets wrong, in numbers and pictures.

Importing the package does not import Mitsuba; :mod:`compare.backend` does
that, once, after choosing the libLLVM and the variant.
"""

__version__ = "0.1.0"
