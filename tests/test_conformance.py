"""The conformance kit (ppsframework.conformance) on every registered body and perception, as a
third party runs it on theirs: ``python -m pytest --pyargs ppsframework.conformance``."""
from ppsframework.conformance import *  # noqa: F401,F403  (the kit's fixtures and tests)
