"""Vertex groups: members and weights.

Blender has no bulk read of vertex-group weights, so these walk the vertices once; they are
called at Bind, or per frame only on small meshes such as cages.
"""

import numpy as np


def _group_index(obj, name):
    group = obj.vertex_groups.get(name)
    if group is None:
        raise ValueError(f'"{obj.name}" has no vertex group "{name}"')
    return group.index


def vertex_group_indices(obj, name):
    """Indices of the vertices in vertex group ``name`` with weight > 0, (k,) int64."""
    gi = _group_index(obj, name)
    idx = [v.index for v in obj.data.vertices for g in v.groups if g.group == gi and g.weight > 0]
    return np.asarray(idx, dtype=np.int64)


def vertex_group_weights(obj, name):
    """Weights of vertex group ``name`` for every vertex, (n,) float64 (0 where unassigned)."""
    gi = _group_index(obj, name)
    weights = np.zeros(len(obj.data.vertices))
    for v in obj.data.vertices:
        for g in v.groups:
            if g.group == gi:
                weights[v.index] = g.weight
    return weights


def has_vertex_group(obj, name):
    """True when the object has a vertex group ``name`` (cheap: no vertex is read)."""
    return obj.vertex_groups.get(name) is not None


def vertex_group_buffer(obj, name):
    """``vertex_group_weights`` as float32, or None without such a group (for checksums;
    walks the vertices, so it is read at Bind and after the mesh changed, not per frame)."""
    if obj.vertex_groups.get(name) is None:
        return None
    return vertex_group_weights(obj, name).astype(np.float32)
