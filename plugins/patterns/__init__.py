"""Built-in pattern operators (one module per operator), registered like a third-party plugin.

identity, dual (d), ambo (a), truncate (t), expand (e), bevel (b), snub (s, chiral),
join (j), kis (k), ortho (o), meta (m), gyro (g, chiral). Snub and gyro on quad bases
give the snub square 3.3.4.3.4 and the Cairo pattern 3.3.4.3.4*.
Shared machinery: :mod:`.topology` (base halfedge arrays), :mod:`.builder`
(tile assembly, provenance, checks), :mod:`.ratios` (exact default placements).
"""

from __future__ import annotations

from polypat import hookimpl

from .ambo import Ambo
from .bevel import Bevel
from .dual import Dual
from .expand import Expand
from .gyro import Gyro
from .identity import Identity
from .join import Join
from .kis import Kis
from .meta import Meta
from .ortho import Ortho
from .snub import Snub
from .truncate import Truncate


def operators():
    """The operator classes, in table order."""
    return [Identity, Dual, Ambo, Truncate, Expand, Bevel, Snub, Join, Kis, Ortho, Meta, Gyro]


@hookimpl
def polypat_register_patterns():
    return [cls.descriptor() for cls in operators()]
