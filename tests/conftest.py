import os

os.environ.setdefault("LCM_DEFAULT_URL", "memq://")
import pydrake  # noqa: E402,F401  (pydrake before torch, as the package does)
