"""The installed solver stack, as far as it decides results: CasADi's version and whether its
DAQP is the one the compiled RTI was verified against. Read from the files, without importing
CasADi, so that a run id (scenario.spec) can cover them at the cost of a lookup.

Below every layer: the run id (scenario), the compiled RTI's build (control.rti) and the Dask
worker check (runs.provenance) must agree on these facts, so they are computed in one place.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
from pathlib import Path

# rti_qp.c re-implements DAQP's LDP and working-set routines on DAQP's workspace fields, so it
# may only be compiled against a DAQP whose headers it was checked against (docs/rti-internals.md
# says how to check a new one). Per verified CasADi release: the sha256 of its include/daqp/*.h
# (daqp_headers_digest); DAQP's headers carry no version macro.
VERIFIED_DAQP = {
    "3.8.2": "639fab0fbb99d19b3fedf6f35429fc6e3054e80cdd30be0a13c4991e965dc21f",  # DAQP 0.5
}


def casadi_version() -> str:
    """The installed CasADi's version (a seam for tests); "none" without CasADi."""
    try:
        return importlib.metadata.version("casadi")
    except importlib.metadata.PackageNotFoundError:
        return "none"


def casadi_root() -> Path | None:
    """The CasADi package's folder, found without importing it (None without CasADi)."""
    spec = importlib.util.find_spec("casadi")
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(next(iter(spec.submodule_search_locations)))


def daqp_headers_digest(include: Path) -> str:
    """sha256 over the DAQP headers in `include` (each file's name and bytes, sorted by name)."""
    digest = hashlib.sha256()
    for header in sorted(include.glob("*.h")):
        digest.update(header.name.encode() + b"\0" + header.read_bytes() + b"\0")
    return digest.hexdigest()


def unverified_daqp() -> str | None:
    """None if the compiled RTI may read this CasADi's DAQP workspace; else why not, one line."""
    version, root = casadi_version(), casadi_root()
    expected = VERIFIED_DAQP.get(version)
    if expected is None:
        verified = ", ".join(sorted(VERIFIED_DAQP))
        return f"CasADi {version}'s bundled DAQP is not verified for the compiled RTI (verified: {verified})"
    include = (root or Path("casadi")) / "include" / "daqp"
    if not include.is_dir():
        return f"CasADi {version} ships no DAQP headers under {include}"
    if daqp_headers_digest(include) != expected:
        return f"the DAQP headers under {include} differ from those CasADi {version} was verified with"
    return None


@functools.cache
def stack_identity() -> tuple[str, bool]:
    """(CasADi version, DAQP verified) of this process, computed once: what run ids hash."""
    return casadi_version(), unverified_daqp() is None
