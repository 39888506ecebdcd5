"""LogExp Deform: rotation-aware morphs, handle edits, cages and in-betweens for Blender.

This file only delegates; see operators/, ui/ and core/.
"""

from . import operators, ui
from .operators import cli


def register():
    operators.register()
    ui.register()
    cli.register()
    operators.live.start()  # finds the bound objects, now that their settings exist


def unregister():
    cli.unregister()
    ui.unregister()
    operators.unregister()
