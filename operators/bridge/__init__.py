"""The one place that reads and writes Blender data; operators, live handlers and the command
line call it and hand numpy arrays to ``core``.

Everything crosses as numpy arrays: positions ``(n, 3)`` float64, triangles ``(m, 3)`` int64,
4x4 matrices float64. By room:

- ``mesh``: vertex positions, triangles, topology, evaluated meshes, curves, face colours;
- ``keys``: shape keys (positions, result keys, mute, add, drivers);
- ``groups``: vertex-group members and weights;
- ``cache``: point-cache files and the Mesh Cache modifier;
- ``objects``: matrices, rotation channels, library links, selection, new mesh objects;
- ``anim``: transform f-curves, sampling and keying transforms, keyed properties;
- ``scene``: frames, render locking, timers, depsgraph updates.

Every public name of the rooms is also a name of this package (``bridge.triangles``).
"""

from .anim import (TRANSFORM_CHANNELS, add_slider, animated_channels, copy_keyframes,
                   depend_on, is_animated, key_property, key_transforms, keyed_frames,
                   sample_basis_matrices, transform_fcurves)
from .cache import add_mesh_cache, check_cache_path, default_cache_path, write_point_cache
from .groups import vertex_group_indices, vertex_group_weights
from .keys import (add_shape_key, drive_key_by_property, ensure_shape_key, key_point_count,
                   key_positions, mute_keys, reference_key_name, remove_result_key,
                   rest_positions, result_key, set_shape_key_positions, shape_key_names,
                   shape_key_positions, shape_keys_linked, unmute_keys, write_key)
from .mesh import (clear_caches, counts, curve_points, evaluated_mesh_in, evaluated_positions,
                   polygon_count, set_face_colors, set_vertex_positions, topology_signature,
                   topology_text, triangle_polygons, triangles, vertex_count,
                   vertex_positions)
from .objects import (EULER_MODES, add_mesh_object, basis_matrix, euler_matrices, evaluated,
                      exists, is_linked, make_active, object_named, rotates_in_euler,
                      rotation_euler, select_only, select_pose_bone, world_matrix)
from .scene import (call_later, changed_objects, file_mesh_objects, in_view, is_alive,
                    is_render_depsgraph, is_rendering, kept_frame, lock_interface_for_render,
                    mesh_objects, object_id, progress, set_frame, set_frame_range,
                    updated_objects)
