"""
Estimate a drive's load, revolution by revolution
=================================================

Calibrate on a rig campaign, estimate a drive the model never saw, and set the
tracked load against the simulator's labels. ``load`` is the tracked
quasi-static load with its ``load_std``; ``load_revolution`` is each
revolution's own measurement, which follows the road's dynamic load.
"""

import matplotlib.pyplot as plt

from smarttire import sample_data
from smarttire.pipeline import evaluate

model = sample_data.model()
print("chosen methods:", dict(model.chosen))

drive = sample_data.drive("load-steps", duration=8.0)
result = evaluate(drive, model)
table = result.table
print(f"{len(table)} revolutions, load error {result.summary['load']['error_mean']:.2f} %")

# %%
# The tracked load with its ±2σ band, the per-revolution measurement, and the
# label. The first revolutions start from the mean of the first measurements.
t = table["time"]
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.fill_between(t, table["load"] - 2 * table["load_std"], table["load"] + 2 * table["load_std"],
                alpha=0.25, label="load ± 2σ")
ax.plot(t, table["load_revolution"], ".", ms=3, label="load_revolution")
ax.plot(t, table["load"], label="load (tracked)")
ax.plot(t, table["true_load"], "k--", lw=1, label="label (quasi-static)")
ax.set_xlabel("time [s]")
ax.set_ylabel("vertical load [N]")
ax.legend(loc="best", fontsize="small")
fig.tight_layout()
