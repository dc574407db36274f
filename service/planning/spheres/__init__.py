"""A conservative sphere-tree collision prefilter, compiled with numba.

It answers "certainly free" or "maybe colliding (these pairs)" for robot states, edges and
polylines, many times faster than mesh checks; the exact (coal) check only confirms the
"maybe"s. Entry points:

- :func:`load_robot_spheres` (``robot.py``): sphere trees of a GeometryModel's objects, built
  once and cached (``~/.cache/plansidecar/spheres/<hash>.npz``).
- :class:`SphereChecker` (``checker.py``): one scene (obstacles, self pairs, allowed pairs).
- :class:`SpherePrefilterFactory` (``prefilter.py``): the planning core's ``Prefilter`` built
  from its ``World``, mirroring every collision pair.

Why "certainly free" is true (the conservativeness argument)
-------------------------------------------------------------
Notation: a body B (link mesh, hull, primitive, attached object) with surface dB; an
obstacle O, a closed connected set (solid primitive or voxel; a mesh obstacle is its
triangles). All tests use exact geometry up to a ``margin_m`` = 0.1 mm slack added to radii.

1. Every level of B's tree covers dB (``tree.py``): dB is cut into triangles with edges
   <= 1 cm; each sphere contains all vertices of the small triangles assigned to it, hence
   the triangles (a ball is convex), plus the tessellation deviation for round primitives.
   The root covers all triangles, each medium sphere the triangles of its leaves.
2. Obstacle tests are exact: the distance from a sphere centre to the solid O (0 inside) is
   compared with the radius (``kernels.primitive_hit``; box, sphere, cylinder, capsule,
   cone in closed form). So if a point x of dB lies in O, the leaf sphere containing x meets
   O, and so do its parent and the root: the descent root -> medium -> leaf cannot stop
   before finding a hit leaf.
3. Surface contact is not all of contact. If B (as a solid) meets O but dB does not, then O
   lies wholly in the interior of B (O is connected and does not cross dB; it has a point in
   B) -- or, symmetrically, B lies inside O, but then dB is inside O and (2) applies. An
   obstacle inside B is caught by the *containment grid* (``tree._containment_grid``): cubic
   cells of 1 cm marked when a small triangle's box (inflated by the margin) touches them, or
   when the cell centre is inside the closed surface (|winding number| >= 0.5). A cell that
   no triangle touches is wholly inside or wholly outside, so its centre decides it: every
   point of the solid B lies in a marked cell. The kernel looks up O's reference point (its
   centre, or a vertex of each mesh triangle) whenever O meets B's root sphere -- which it
   must when O is inside B -- and reports ``HIT_INSIDE``.
4. Self pairs: if the surfaces of A and B meet at x, the leaves containing x in both trees
   meet, and the dual descent (always splitting the larger of two overlapping spheres)
   reaches them. A body inside the other is caught as in (3) with a point of the inner body
   (``HIT_SELF_INSIDE``); it needs overlapping roots, which the kernel checks first.
5. Coal's semantics: coal treats a BVH mesh as its triangles (a box wholly inside a link mesh
   is *not* a contact for coal) and primitives / convex hulls as solids. Steps 1-4 cover both:
   surface contact via the spheres, containment via the grids. So the test suite's property
   holds -- whenever coal reports a contact for a checked pair, the spheres report that pair --
   and ``HIT_INSIDE`` additionally flags a physical overlap that coal's mesh-mesh and
   mesh-primitive checks cannot see (the core may treat it as a collision outright).
6. Hull certificates (``kernels._hull_vs_primitive``): where a body that coal treats as a
   convex solid (a link's hull, a box) has a fine sphere meeting a box or cylinder obstacle,
   the kernel looks for a plane with more than ``HULL_MARGIN_M`` (0.1 mm) of room on each side:
   along the obstacle's axes (every hull vertex projected) and along the hull's face normals
   (each plane's offset bounds the vertices; the solid's extent along a direction is closed
   form), then along the directions GJK finds (two edges are often the closest features).
   Such a plane proves the two solids apart, so the pair is dropped, as coal would find it.
   A hull vertex more than 10 um inside an obstacle that is exactly its world object's shape,
   or a point of the hull that GJK finds within 10 um of it, proves contact (``HIT_CERTAIN``):
   the core needs no exact check to refuse the state (it counts 50 um as contact). Neither
   GJK verdict rests on its convergence: the plane's room is the support functions' own
   bound, the point a convex combination of hull and solid points. Anything else stays a
   "maybe".
7. Edges: states are checked at an L-inf joint step <= ``max_step_rad``, the same discrete
   guarantee as the core's mesh checks (see ``checker.py`` of the core); the spheres make no
   claim between checked states.

Limits: open (non-watertight) meshes have no well-defined interior; their grid marks cells by
the winding-number threshold, so step 3 is only as good as the mesh (step 1-2, the part coal
can see, holds regardless). A robot body wholly inside a closed *mesh* obstacle is not
detected (coal does not see it either). Mimic, planar and free-flyer joints are not supported
(``kinematics.joint_tree`` raises; the prefilter factory then returns None).
"""

from .numba_cache import drop_stale_cache

drop_stale_cache()  # before any kernel is loaded from numba's cache

from .checker import (  # noqa: E402
    HIT_CERTAIN,
    HIT_INSIDE,
    HIT_OBSTACLE,
    HIT_SELF,
    HIT_SELF_INSIDE,
    ScanResult,
    SphereChecker,
    StatesResult,
)
from .kinematics import JointTree, dof_from_pinocchio_q, joint_tree  # noqa: E402
from .obstacles import Obstacle, UnsupportedObstacle, obstacle_from_coal  # noqa: E402
from .prefilter import SpherePrefilter, SpherePrefilterFactory  # noqa: E402
from .robot import RobotSpheres, default_cache_dir, load_robot_spheres, tree_for  # noqa: E402
from .surfaces import UnsupportedGeometry  # noqa: E402
from .tree import TreeParams  # noqa: E402
from .warmup import warm_up  # noqa: E402

__all__ = [
    "HIT_CERTAIN", "HIT_INSIDE", "HIT_OBSTACLE", "HIT_SELF", "HIT_SELF_INSIDE", "JointTree", "Obstacle", "RobotSpheres",
    "ScanResult", "SphereChecker", "SpherePrefilter", "SpherePrefilterFactory", "StatesResult", "TreeParams",
    "UnsupportedGeometry", "UnsupportedObstacle", "default_cache_dir", "dof_from_pinocchio_q", "joint_tree",
    "load_robot_spheres", "obstacle_from_coal", "tree_for", "warm_up",
]
