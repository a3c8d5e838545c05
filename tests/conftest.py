"""Test configuration.

Hypothesis runs derandomized: the examples are a fixed function of each test, so a CI run is
reproducible and cannot fail by the luck of a seed. For a fresh random search, run
``pytest --hypothesis-profile=explore``.
"""

from hypothesis import settings

settings.register_profile("default", derandomize=True, deadline=None)
settings.register_profile("explore", derandomize=False, deadline=None, max_examples=500)
settings.load_profile("default")
