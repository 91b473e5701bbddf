# %% [markdown]
# # Fig. 7 and Fig. 11 of Elmasry & Liermann (FPMC2013) from Python
#
# A notebook-style script (cells marked `# %%`: runs as a script, or cell by cell in VS Code /
# Jupytext). Run from the repository root after `pip install .` and `pip install matplotlib`:
#
#     python python/examples/fig7_fig11.py [OUT_DIR]
#
# It writes `fig7_phase_margin_map.png` and `fig11_held_force.png` into OUT_DIR (default
# `out/python`), the analogues of the CLI's `reproduce` figures (docs/reproduction.md).
# SI inside; the axes in the paper's units (V/bar, N/mm, mm).

# %%
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt
import numpy as np

import pneumatic_teleop as pt

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "out/python")
out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## Fig. 7: phase margin over (K_p, K_s), controller sampled at 1 kHz
# The reproduction's grid: K_p 0.5…6 V/bar, K_s 0.2…6 N/mm, 45 × 45 points.

# %%
rig = pt.load_scenario("urdf/teleop_5m.urdf")
kp = np.linspace(0.5, 6.0, 45) * 1e-5  # V/bar -> V/Pa
ks = np.linspace(0.2, 6.0, 45) * 1e3  # N/mm -> N/m
m = pt.stability_map(rig, kp, ks, timing="sampled")
pm = m.stable_margin()  # NaN where the closed loop is unstable

fig, ax = plt.subplots(figsize=(8, 6))
cs = ax.contourf(kp * 1e5, ks * 1e-3, pm.T, levels=np.arange(0, 95, 5), cmap="viridis")
lines = ax.contour(kp * 1e5, ks * 1e-3, pm.T, levels=[60, 70, 80], colors="white")
ax.clabel(lines, fmt="%d°")
op_kp, op_ks = m.operating_point
ax.plot(op_kp * 1e5, op_ks * 1e-3, "r*", ms=14, label="paper's gains")
ax.set_xlabel("K_p [V/bar]")
ax.set_ylabel("K_s [N/mm]")
ax.set_title("Phase margin (stable closed loop), 5 m rig, sampled 1 kHz")
fig.colorbar(cs, label="phase margin [deg]")
ax.legend(loc="upper right")
fig.savefig(out / "fig7_phase_margin_map.png", dpi=120)
print("wrote", out / "fig7_phase_margin_map.png")

# %% [markdown]
# ## Fig. 11: slave held, 10 N ramp on the master rod
# Force on the master against x_m − x_s, controller on and passive, with the linear model's
# stiffnesses as dashed lines.

# %%
lin = pt.linearize(rig)
k_closed = lin["closed_loop_stiffness_n_per_m"]
k_passive = lin["passive_stiffness_n_per_m"]
runs = {
    "simulated, controller on": pt.run(pt.load_scenario("assets/scenarios/held_ramp_5m.toml")),
    "simulated, passive (controller off)": pt.run(
        pt.load_scenario("assets/scenarios/held_ramp_passive_5m.toml")
    ),
}

fig, ax = plt.subplots(figsize=(8, 5.5))
for label, r in runs.items():
    t = r.trace
    dx_mm = ((t["x_master_m"] - t["x_master_m"][0]) - (t["x_slave_m"] - t["x_slave_m"][0])) * 1e3
    ax.plot(dx_mm[::5], t["f_hand_n"][::5], label=label)
    print(f"{label}: steady stiffness {r.summary['steady_stiffness_n_per_m'] * 1e-3:.3f} N/mm")
for k, label in [(k_closed, "linear, controller on"), (k_passive, "linear, passive")]:
    x_mm = np.array([0.0, 10.0 / k * 1e3])
    ax.plot(x_mm, k * x_mm * 1e-3, "--", label=f"{label}: {k * 1e-3:.3f} N/mm")
ax.set_xlabel("x_m − x_s [mm]")
ax.set_ylabel("force on the master [N]")
ax.set_title("Slave held, 10 N ramp on the master (5 m rig)")
ax.legend()
fig.savefig(out / "fig11_held_force.png", dpi=120)
print("wrote", out / "fig11_held_force.png")
