"""Blender scenarios: plain functions that run inside a fresh bpy process (see ../harness.py).

Each module here imports bpy at its top, so none may be imported by pytest itself; the test
modules name a scenario as "module.function" and `blender.run` calls it in a subprocess.
`scene` holds the scene builders and helpers the scenarios share; `addon` is the one place
that names the add-on's internal modules.
"""
