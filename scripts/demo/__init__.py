"""`make demo` (``python -m scripts.demo``): the four tools on generated scenes, rendered
headless into out/demo, each beside Blender's own tool, plus the core's measured figures.

One module per tool (``inbetween``, ``morph``, ``edit``, ``cage``), each with ``PICTURES`` and
``run(out_dir, core, pictures, check)``; ``scene`` builds and renders, ``replay`` checks that
the saved .blend files play without the extension, ``figures`` measures the core.
"""
