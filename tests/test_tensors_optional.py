"""torch stays optional: the package imports without it, and the tensor copy names it."""

import subprocess
import sys

from conftest import ROOT

# A child process in which `import torch` fails, whether or not torch is installed.
_WITHOUT_TORCH = """
import sys
sys.modules["torch"] = None
sys.path.insert(0, {path!r})
import numpy as np
import linefollow, linefollow.tensors
assert "torch" not in [m for m in sys.modules if sys.modules[m] is not None]
try:
    linefollow.tensors.copy_batch(np.zeros((2, 6, 8, 1), np.uint8), None)
except ImportError as e:
    print("ImportError:", e)
"""


def test_linefollow_imports_without_torch_and_the_copy_names_the_missing_dependency():
    code = _WITHOUT_TORCH.format(path=str(ROOT / "python-client" / "python"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "ImportError: linefollow.tensors needs torch" in out.stdout
