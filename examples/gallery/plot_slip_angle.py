"""
Slip angle from the lateral deflection profile
==============================================

A slip sweep: the slip angle estimated each revolution from the lateral
acceleration channel (the method the calibration chose by cross-validation)
against the label. The sample campaign holds only three slip angles (−4, 0,
+4°) at one load, so the fit is coarse; a full rig campaign sweeps −5…+5° in
1° steps at three loads.
"""

import matplotlib.pyplot as plt

from smarttire import sample_data
from smarttire.pipeline import evaluate

model = sample_data.model()
drive = sample_data.drive("slip-sweep", duration=8.0)
result = evaluate(drive, model)
table = result.table
print("slip angle method:", model.chosen["slip_angle"])
print(f"slip angle RMS error {result.summary['slip_angle']['error_rms']:.3f} deg")

fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(table["time"], table["slip_angle"], label="estimate")
ax.plot(table["time"], table["true_slip_angle"], "k--", lw=1, label="label")
ax.set_xlabel("time [s]")
ax.set_ylabel("slip angle [deg]")
ax.legend()
fig.tight_layout()
