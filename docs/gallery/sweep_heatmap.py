# %% [markdown]
# # A sweep and its heat map
#
# How cold does the ξξ̇ + ηη̇ feedback get the paper's dumbbell in 10 ms, as a function of the
# polarisation's ellipticity θ and the feedback strength χ? A `[sweep]` table turns one config
# into a grid of ensembles (see *Sweeps and clusters*); `nanorotor.sweep` sends its chunks of
# trajectories to Dask and returns one Dataset with a dimension per swept key. Here a small
# grid, 5 angles × 4 strengths with 30 trajectories per point, on an in-process Dask client
# (two threads: no worker processes to start). Without `client` the sweep starts a local
# cluster of worker processes; `scheduler="tcp://host:8786"` sends it to a remote one. The
# numbers are the same on each.

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
from distributed import Client

import nanorotor
from nanorotor import plot

config = """
[trap]
angular_frequency = 2.19e6
[feedback]
signal = "xi+eta"
strength = "1e7 s/m^2"
[run]
trajectories = 30
duration = "10 ms"
seed = 1
[output]
sample_interval = "0.5 ms"
variables = ["energy"]

[sweep]
trap.ellipticity = { start = 0, stop = 0.3927, num = 5 }      # 0 ... 4 pi/32
feedback.strength = { start = "1e7 s/m^2", stop = "1e9 s/m^2", num = 4, scale = "log" }
"""
with Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None) as client:
    ds = nanorotor.sweep(config, client=client, progress=False)
ds["final_energy_mean"]

# %% [markdown]
# Each cell is the ensemble's mean energy after 10 ms. In linear light (θ = 0) the precession
# mode is not cooled whatever χ, and the energy stays near k_B T; elliptical light couples the
# two modes, and a stronger χ cools faster.

# %%
fig, ax = plt.subplots(figsize=(7, 4.5))
plot.sweep_map(ds, "final_energy_mean", ax=ax, log=True)
plt.show()

# %%
table = ds["final_energy_mean"].to_pandas()
table.index = [f"theta = {v:.3f}" for v in table.index]
table.columns = [f"chi = {v:.2g}" for v in table.columns]
table.round(2)
