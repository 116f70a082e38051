"""The head as two joined blocks (Gum 1973, Appendix B): mass, lateral inertia, centre of mass.

The seed computes the head's moment of inertia about the longitudinal (x) axis through the first
cervical from two right parallelepipeds of uniform density: the larger one above the pivot, the
smaller one (the lower head with the mouth cavity, its lower density folded into a smaller volume)
below and behind it. The same model gives the pivot-to-centre-of-mass distance that the neck's
gravity torque needs and the seed does not print.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cueing import validation
from cueing.errors import InputError

#: Block bounds [m] as (x_min, x_max), (y_min, y_max), (z_min, z_max), x forward, y right and
#: z UP from the pivot (the seed's integration limits, Appendix B).
GUM1973_BLOCKS = (
    ((-0.076, 0.102), (-0.076, 0.076), (0.0, 0.127)),
    ((-0.076, 0.0), (-0.076, 0.076), (-0.076, 0.0)),
)


@dataclass(frozen=True)
class HeadBlocks:
    """Uniform-density head made of axis-aligned blocks about the neck pivot.

    Parameters
    ----------
    mass : float
        Head mass [kg]. Gum 1973: 4.6 kg.
    blocks : tuple of ((x0, x1), (y0, y1), (z0, z1))
        Block bounds [m] relative to the pivot, z up. Default: the seed's two blocks.

    Notes
    -----
    For a block, rho * int (y^2 + z^2) dV = rho Lx [ (y1^3 - y0^3) Lz + (z1^3 - z0^3) Ly ] / 3,
    with rho = mass / total volume. The seed's integrals give 25.1e-6 and 3.38e-6 m^5 (sum 28.5e-6),
    V = 0.00432 m^3, rho = 1.06e3 kg/m^3 and I_x = 0.0304 kg m^2.
    """

    mass: float = 4.6
    blocks: tuple = GUM1973_BLOCKS

    def __post_init__(self):
        validation.positive(self.mass, "mass")
        for i, block in enumerate(self.blocks):
            lengths = [hi - lo for lo, hi in block]
            if len(block) != 3 or min(lengths) <= 0:
                raise InputError(f"blocks[{i}]: expected three (min, max) pairs with max > min, got {block!r}")

    @property
    def volume(self) -> float:
        """Total volume [m^3]."""
        return float(sum(np.prod([hi - lo for lo, hi in b]) for b in self.blocks))

    @property
    def density(self) -> float:
        """Uniform density [kg/m^3]."""
        return self.mass / self.volume

    def inertia_integrals(self) -> tuple[float, ...]:
        """int (y^2 + z^2) dV of each block [m^5] (the seed's I_x1 / rho and I_x2 / rho)."""
        out = []
        for (x0, x1), (y0, y1), (z0, z1) in self.blocks:
            lx, ly, lz = x1 - x0, y1 - y0, z1 - z0
            out.append(lx * ((y1**3 - y0**3) * lz + (z1**3 - z0**3) * ly) / 3.0)
        return tuple(out)

    @property
    def lateral_inertia(self) -> float:
        """Moment of inertia about the x axis through the pivot [kg m^2]."""
        return self.density * sum(self.inertia_integrals())

    @property
    def centre_of_mass_height(self) -> float:
        """Height of the centre of mass above the pivot [m] (volume-weighted block centroids)."""
        volumes = [np.prod([hi - lo for lo, hi in b]) for b in self.blocks]
        heights = [0.5 * (b[2][0] + b[2][1]) for b in self.blocks]
        return float(np.dot(volumes, heights) / np.sum(volumes))
