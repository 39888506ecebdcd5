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
- ``rollback``: all-or-nothing changes (what a failed bake added is removed again);
- ``scene``: frames, render locking, timers, depsgraph updates.

Every public name of the rooms is also a name of this package (``bridge.triangles``).
"""

from .anim import (TRANSFORM_CHANNELS, add_slider, animated_channels, copy_keyframes,
                   depend_on, is_animated, key_property, key_transforms, keyed_frames,
                   property_path,
                   sample_basis_matrices, transform_fcurves)
from .cache import (add_mesh_cache, cache_file_name, cache_paths, check_cache_path,
                    default_cache_path, mesh_cache_modifiers, point_cache_writer,
                    relative_to_blend, remove_modifier)
from .groups import (has_vertex_group, vertex_group_buffer, vertex_group_indices,
                     vertex_group_weights)
from .keys import (add_shape_key, drive_key_by_property, key_buffer, key_checksum,
                   key_point_count, key_positions, key_states, mute_keys, reference_key_name,
                   relative_key_name, remove_result_key, rest_buffer, rest_positions,
                   restore_key_state, result_key, set_shape_key_positions, shape_key_names,
                   shape_key_positions, shape_keys_linked, shown_key_positions, unmute_keys,
                   write_key)
from .mesh import (clear_caches, counts, curve_points, evaluated_mesh_in, evaluated_positions,
                   polygon_count, set_face_colors, set_vertex_positions, topology_buffer,
                   topology_signature, topology_text, triangle_polygons, triangles, vertex_count,
                   vertex_positions)
from .objects import (EULER_MODES, add_mesh_object, basis_matrix, check_world_stretch,
                      euler_matrices, evaluated, exists, is_linked, make_active,
                      make_single_user, mesh_users, object_named, objects_using,
                      rotates_in_euler, rotation_euler, select_only, select_pose_bone,
                      world_matrix, world_stretch)
from .rollback import all_or_nothing
from .scene import (call_later, changed_objects, file_mesh_objects, in_view, is_alive,
                    is_headless, is_render_depsgraph, is_rendering, kept_frame,
                    lock_interface_for_render, mesh_objects, object_id, progress,
                    ProgressDisplay, set_frame, set_frame_range, updated_objects)
