"""Suite-wide test settings (pytest loads this before every package's tests).

Property tests are derandomized by default: each run tries the same examples, so the suite is
deterministic and a failure reproduces on the next run. ``HYPOTHESIS_PROFILE=explore`` draws
new random examples (to hunt for new counterexamples, not for CI).
"""

import os

from hypothesis import settings

settings.register_profile('deterministic', derandomize=True, print_blob=True)
settings.register_profile('explore', derandomize=False, print_blob=True)
settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'deterministic'))
