"""One command regenerates the thesis' tables and figures and checks its claims:
``mavcore reproduce [--quick] [--only AREA,...] --out DIR``.

- :mod:`~mavcore.reproduce.items`: the registry of items (thesis chapter, the tables and
  figures each covers, quick and full parameters), each calling a capability's own API;
- :mod:`~mavcore.reproduce.claims`: the thesis' claims, each with its value, ours and a
  verdict computed by a stated rule;
- :mod:`~mavcore.reproduce.cache`: per-item results keyed by an input hash;
- :mod:`~mavcore.reproduce.render`: ``index.html``, ``report.md``, ``claims.yaml``/``.md``.
"""

from mavcore.reproduce.claims import CLAIMS, Claim, ClaimResult, check_claims
from mavcore.reproduce.registry import AREAS, Item, ItemContext, ItemOutput
from mavcore.reproduce.runner import Reproduction, reproduce

__all__ = [
    "AREAS",
    "CLAIMS",
    "Claim",
    "ClaimResult",
    "Item",
    "ItemContext",
    "ItemOutput",
    "Reproduction",
    "check_claims",
    "reproduce",
]
