"""Explicit bounds on what one request may carry.

Every bound is enforced before any planning work starts, so no request can make the server
spend unbounded memory or time decoding it. Operators can raise the message size on the
command line; the rest are fixed so that every server answers the same request the same way.
"""

from __future__ import annotations

MAX_MESSAGE_BYTES = 8 * 1024 * 1024
"""Default ZMQ_MAXMSGSIZE: larger frames are dropped by ZMQ before they reach the server."""

MAX_NESTING = 32
"""Deepest container nesting accepted in a request (a world is ~6 levels deep)."""

MAX_ARRAY_LEN = 1_000_000
"""Longest msgpack array or map accepted by the decoder."""

MAX_STR_LEN = 4096
"""Longest string accepted anywhere in a request."""

MAX_JOINTS = 64
"""Most joint values in ``joint_state`` or names in ``target_joints``."""

MAX_COLLISION_OBJECTS = 256
"""Most collision objects (plus attached objects) in one world update and in one scene."""

MAX_SHAPES_PER_OBJECT = 64
"""Most primitives plus meshes in one collision object."""

MAX_SHAPES_PER_SCENE = 1024
"""Most primitives plus meshes in one scene: building collision pairs grows faster than the
shape count (0.08 s for 256 shapes, 1 s for 1024, 42 s for 4096), so one request at
256 objects x 64 shapes could pin a worker for its whole deadline."""

MAX_MESH_VERTICES = 100_000
MAX_MESH_TRIANGLES = 200_000
"""Per world update, summed over all meshes."""

MAX_OCTOMAP_POINTS = 200_000
"""Most points in one point-cloud (octomap) update."""

MAX_DIMENSION_M = 100.0
"""Largest primitive dimension or |coordinate| in metres; a 10^9 m box is a mistake."""

MAX_WAYPOINTS = 256
"""Most Cartesian waypoints in one request."""

MAX_ALLOWED_COLLISIONS = 4096
"""Most allowed-collision pairs in one world update."""

MAX_TRAJECTORY_ROWS = 100_000
"""Most rows a reply may carry (duration / sample_dt); longer plans are refused."""

MAX_PLANNING_TIME_S = 30.0
"""Cap on ``allowed_planning_time``; the server may lower it further."""

MAX_SCENES = 64
"""Named scenes kept by one server; the least recently used is evicted past this."""

MAX_STORED_TRIANGLES = 1_000_000
"""Mesh triangles kept over all scenes of one server (each costs the server ~250 bytes);
least recently used scenes are evicted past this."""

MAX_REMEMBERED_EVICTIONS = 4096
"""Evicted scene names remembered, so their owners are told to resend the world."""
