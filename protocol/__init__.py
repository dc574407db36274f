"""The wire format the server and the client share: msgpack maps in ZMQ frames.

Nothing here knows about planning or sockets: it turns bytes into validated values and back.
"""

from .codec import decode, encode
from .envelope import Envelope, Incoming, split_frames
from .errors import ProtocolError
from .messages import (
    ENDPOINTS,
    PLANNER_IDS,
    PlanRequest,
    Request,
    error_reply,
    parse_plan,
    parse_request,
    parse_seed,
    plan_failure,
    request_id_of,
)
from .status import ErrorCode, PlanStatus, code_of, with_detail
from .world import (
    AttachedObject,
    CollisionObject,
    Mesh,
    Octomap,
    Pose,
    Primitive,
    WorldUpdate,
    parse_world_update,
)

__all__ = [
    "ENDPOINTS", "PLANNER_IDS", "AttachedObject", "CollisionObject", "Envelope", "ErrorCode", "Incoming",
    "Mesh", "Octomap", "PlanRequest", "PlanStatus", "Pose", "Primitive", "ProtocolError", "Request",
    "WorldUpdate", "code_of", "decode", "encode", "error_reply", "parse_plan", "parse_request",
    "parse_seed", "parse_world_update", "plan_failure", "request_id_of", "split_frames", "with_detail",
]
