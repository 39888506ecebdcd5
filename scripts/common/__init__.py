"""What the demo and the benchmarks share: generated meshes (``meshes``), Blender-side helpers
(``blender``, needs bpy) and process, timing and memory helpers (``process``)."""
