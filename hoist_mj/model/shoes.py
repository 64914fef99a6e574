"""The four roller cage shoes: their numbering and which guide each runs on (docs/paper.md §2).

The lateral axis ``x`` points from guide A to guide B.  Shoes 1 and 3 run on
guide A (at ``-x``), shoes 2 and 4 on guide B (at ``+x``); 1 and 2 are the
lower pair.  This module imports nothing of the project, so every layer
(parameters, sensors, guides, plants, controllers) can use it.
"""

from __future__ import annotations

import numpy as np

#: Guide of each shoe, shoes 1..4.
SHOE_SIDES = ("A", "B", "A", "B")
#: +1 where a positive buffer deflection means the shoe moved in +x (side A).
SIDE_SIGN = {"A": 1.0, "B": -1.0}


def shoe_side_signs() -> np.ndarray:
    """Per shoe: +1 on side A, -1 on side B (the direction a face pushes in x)."""
    return np.array([SIDE_SIGN[s] for s in SHOE_SIDES])
