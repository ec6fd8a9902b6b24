"""The ligand figure from the package: F̄_ad against ρ̄_l with its saturation kink, drawn
with matplotlib (headless). `python python/examples/ligand_figure.py [OUT.png]`."""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import cellad  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "output" / "examples" / "ligand-python.png"

branch = cellad.sweep(ROOT / "sweeps" / "ligand.json").branches["rho_l"]
kink = branch.kinks()[0]
points = branch.points
fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(points["rho_l"], points["F_ad"], label="F̄_ad")
ax.plot([kink["value"]], [kink["F_ad"]], "ko", label=f"kink, ρ̄_l* = {kink['value']:.5f}")
ax.set_xlabel("ligand density ρ̄_l")
ax.set_ylabel("adhesion force F̄_ad [p_f0 (2r₀)²]")
ax.legend()
fig.tight_layout()
fig.savefig(out, dpi=120)
print(f"kink at rho_l* = {kink['value']:.5f}, F_ad* = {kink['F_ad']:.6f}; wrote {out}")
