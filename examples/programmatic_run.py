"""Runs from Python: the paper's Case 2 under the linear and the nonlinear PID, compared in one figure.

Writes the two run records and ``examples_out/case2_error.png`` (the payload's
position error norm against time). ``python examples/programmatic_run.py [OUT]``.
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cooppin import RunOptions, load_record, simulate  # noqa: E402

out = Path(sys.argv[1] if len(sys.argv) > 1 else "examples_out")
fig, ax = plt.subplots(figsize=(7, 3.5))
for controller in ("pid", "npid"):
    _, result, summary = simulate(RunOptions(case="2", controller=controller), out=out / controller)
    record = load_record(out / controller)  # what anyone can load from the files alone
    error = np.linalg.norm(record.task("e")[:, :2], axis=1)  # |x_od - x_o| in the plane [m]
    ax.semilogy(record.t, error, label=f"{controller}: ISE {summary['metrics']['ISE']:.3g}")
    print(repr(record))
ax.set(xlabel="t [s]", ylabel="|e| [m]", title="Case 2, paper's gains and disturbance (98)")
ax.legend()
fig.tight_layout()
fig.savefig(out / "case2_error.png", dpi=120)
print(f"wrote {out / 'case2_error.png'}")
