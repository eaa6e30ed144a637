"""
Streaming: the same table, block by block
=========================================

On the vehicle the samples arrive in blocks. :class:`smarttire.streaming.StreamingEstimator`
returns each revolution as soon as it is complete, and whatever the block size,
it gives the rows the whole-recording estimate gives, as long as the blocks
carry the channels the recording has (here the wheel speed from the CAN bus
too: without it, the load methods' speed term uses the speed from the
revolution period, and the numbers differ by a few newtons).
"""

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from smarttire import sample_data
from smarttire.pipeline import estimate
from smarttire.streaming import StreamingEstimator

model = sample_data.model()
drive = sample_data.drive("straight", duration=4.0)

stream = StreamingEstimator(model, drive.sample_rate, metadata=drive.metadata)
rows = []
block = 500  # samples, 0.1 s at 5 kHz
names = ("time", "acc_radial", "acc_tangential", "acc_lateral", "pressure", "speed")
channels = {name: drive[name] for name in names}
for start in range(0, len(drive), block):
    piece = {name: values[start:start + block] for name, values in channels.items()}
    rows += stream.push(piece)
rows += stream.flush()
streamed = pd.DataFrame(rows)

batch = estimate(drive, model).table
print(f"{len(streamed)} revolutions streamed, {len(batch)} in the batch estimate")
print("largest load difference [N]:",
      float(np.nanmax(np.abs(streamed["load"].to_numpy() - batch["load"].to_numpy()))))

fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(batch["time"], batch["load"], lw=3, alpha=0.4, label="whole recording")
ax.plot(streamed["time"], streamed["load"], "o", ms=3, label="streamed in 0.1 s blocks")
ax.set_xlabel("time [s]")
ax.set_ylabel("load [N]")
ax.legend()
fig.tight_layout()
