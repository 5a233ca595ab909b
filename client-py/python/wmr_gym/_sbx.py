"""Importing SBX (the JAX versions of SB3's algorithms, the ``sbx`` extra) for training and for
the benchmark: one place for its install hint and for the one warning it cannot help.

Its distributions come from ``tfp-nightly``, which reads ``jax.core.pytype_aval_mappings`` at
import, a name JAX deprecates; that DeprecationWarning (TFP's, not ours or SBX's) is ignored
while importing, every other warning is left as it is.
"""

from __future__ import annotations

import warnings
from typing import Any

#: The deprecation TFP's JAX substrate raises at import.
_TFP_DEPRECATION = r"jax\.core\.pytype_aval_mappings is deprecated"


def import_sbx(what: str) -> Any:
    """The ``sbx`` module; ``ValueError`` naming `what` needs it and how to install it."""
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=_TFP_DEPRECATION, category=DeprecationWarning)
            import sbx
    except ImportError as e:
        raise ValueError(f"{what} is SBX's: install the sbx extra (pip install 'wmr-gym[sbx]'): {e}") from e
    return sbx
