"""The optional engines sysid runs on: `mujoco.sysid` (its extra) and Pinocchio.

    mjs = mujoco_sysid()          # the populated mujoco.sysid module, or a UserError
    pin = pinocchio()             # pinocchio, or a UserError naming the package

`import mujoco.sysid` succeeds without the `mujoco[sysid]` extra but leaves the module
empty (its `__init__` swallows the missing dependencies), so the check is on a name it
exports, not on the import.
"""

from __future__ import annotations

from types import ModuleType

from robots.errors import UserError

EXTRA = "pip install 'mujoco[sysid]'"


def mujoco_sysid() -> ModuleType:
    """The mujoco.sysid module with its optional dependencies, or a one-line UserError."""
    try:
        import mujoco.sysid as mjs
    except ImportError:
        mjs = None
    if mjs is None or not hasattr(mjs, "optimize") or not hasattr(mjs, "ModelSequences"):
        raise UserError(f"mujoco.sysid is installed without its dependencies; {EXTRA}")
    return mjs


def pinocchio() -> ModuleType:
    """pinocchio, or a one-line UserError naming the package to install."""
    try:
        import pinocchio as pin
    except ImportError:
        raise UserError("the regressor method needs Pinocchio: pip install pin") from None
    return pin
