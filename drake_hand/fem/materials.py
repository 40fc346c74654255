"""Materials of the soft segments: Young's modulus from the published Shore A hardness.

The article casts its flexible bodies from Polymer I (PMC-790, Smooth-On, Shore 90A) and
Polymer II (VytaFlex 60, Smooth-On, Shore 60A). Their makers publish hardness, not a
modulus, so E is estimated from Shore A through Gent's relation (A. N. Gent, "On the
relation between indentation hardness and Young's modulus", Rubber Chem. Technol. 31, 1958),

    E [MPa] = 0.0981 (56 + 7.62336 S) / (0.137505 (254 - 2.54 S)),     S = Shore A in (0, 100)   (1)

It is an estimate for rubbers (about +-30 % against measured moduli; it diverges as S -> 100),
not a measured value: Eq. (1) gives 3.6 MPa for 60A and 20.8 MPa for 90A. The default
finger's PRB stiffness assumes E = 4.3 MPa, the 60A class.

Poisson's ratio. Cast elastomers are nearly incompressible (nu ~ 0.49), but linear
tetrahedra lock volumetrically as nu -> 0.5 (a 0.49 cantilever bends less than a third of
its true deflection at 4 elements through the thickness). A slender segment's bending
stiffness E I does not depend on nu, and nu enters the beam's tip deflection only through
Timoshenko's shear term (below 2 % for the finger's segments), so the FEM runs use
``FEM_POISSON_RATIO`` = 0.3 by default and say so; ``--poisson`` changes it.
"""

from __future__ import annotations

import dataclasses
import math

from drake_hand.errors import InputError

FEM_POISSON_RATIO = 0.3
# Density of cast polyurethane rubbers (VytaFlex 60: 1.0 g/cc; PMC-790: 1.04 g/cc).
ELASTOMER_DENSITY_kg_per_m3 = 1020.0


def gent_youngs_modulus_Pa(shore_a: float) -> float:
    """Eq. (1): Young's modulus in Pa from the Shore A hardness (Gent, 1958)."""
    shore_a = float(shore_a)
    if not math.isfinite(shore_a) or not 0.0 < shore_a < 100.0:
        raise InputError(f"Shore A hardness must lie in (0, 100), got {shore_a:g}")
    return 1e6 * 0.0981 * (56.0 + 7.62336 * shore_a) / (0.137505 * (254.0 - 2.54 * shore_a))


@dataclasses.dataclass(frozen=True)
class Polymer:
    """A cast elastomer of the article: its name, published Shore A hardness and density."""

    name: str
    product: str
    shore_a: float
    density_kg_per_m3: float = ELASTOMER_DENSITY_kg_per_m3

    @property
    def youngs_modulus_Pa(self) -> float:
        return gent_youngs_modulus_Pa(self.shore_a)


POLYMERS = {
    "polymer-1": Polymer("Polymer I", "PMC-790", 90.0, 1040.0),
    "polymer-2": Polymer("Polymer II", "VytaFlex 60", 60.0, 1000.0),
}


def check_poisson_ratio(poisson_ratio: float) -> float:
    poisson_ratio = float(poisson_ratio)
    if not math.isfinite(poisson_ratio) or not -1.0 < poisson_ratio < 0.5:
        raise InputError(f"Poisson's ratio must lie in (-1, 0.5) (0.5 is incompressible, which linear "
                         f"tetrahedra cannot represent), got {poisson_ratio:g}")
    return poisson_ratio


def check_youngs_modulus_Pa(youngs_modulus_Pa: float) -> float:
    youngs_modulus_Pa = float(youngs_modulus_Pa)
    if not math.isfinite(youngs_modulus_Pa) or youngs_modulus_Pa <= 0.0:
        raise InputError(f"Young's modulus must be positive in Pa, got {youngs_modulus_Pa:g}")
    return youngs_modulus_Pa
