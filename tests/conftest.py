import os

os.environ.setdefault("LCM_DEFAULT_URL", "memq://")
import pydrake  # noqa: E402,F401  (pydrake before torch, as the package does)

import torch  # noqa: E402

torch.set_num_threads(1)  # the tests' digests are single-threaded, as the command lines' default
