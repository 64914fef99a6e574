"""Write examples/faults/survey_b.csv: a synthetic guide survey (not measured), 0.5 m spacing.

The shape is what an alignment survey shows: a slow lean, a bow between two
buntons and small point-to-point scatter, starting and ending on the line.
"""

from pathlib import Path

import numpy as np

from hoist_mj.io_safe import write_text

OUT = Path(__file__).resolve().parents[1] / "examples" / "faults" / "survey_b.csv"


def main() -> None:
    z = np.arange(10.0, 34.0 + 1e-9, 0.5)
    s = (z - z[0]) / (z[-1] - z[0])
    rng = np.random.Generator(np.random.PCG64(11))
    lean = 0.004 * np.sin(np.pi * s)  # 4 mm lean over the surveyed length
    bow = np.where((z > 20.0) & (z < 25.0), 0.002 * np.sin(np.pi * (z - 20.0) / 5.0), 0.0)
    scatter = 0.0003 * rng.standard_normal(z.size) * np.sin(np.pi * s)
    y = lean + bow + scatter
    y[0] = y[-1] = 0.0
    lines = ["position_m,offset_m"] + [f"{a:.3f},{b:.6f}" for a, b in zip(z, y)]
    write_text(OUT, "\n".join(lines) + "\n")
    print(f"wrote {OUT} ({z.size} points)")


if __name__ == "__main__":
    main()
