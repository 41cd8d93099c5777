"""nav_msgs/OccupancyGrid <-> usv_core OccupancyMap."""
from __future__ import annotations

import array

import numpy as np
from nav_msgs.msg import MapMetaData, OccupancyGrid

from usv_common.geometry import MessageError, unit_quaternion_yaw, yaw_to_quaternion
from usv_core.maps import OccupancyMap
from usv_core.maps.occupancy import MapError


def grid_to_map(msg: OccupancyGrid) -> OccupancyMap:
    """OccupancyMap of an OccupancyGrid (cells >= 65 occupied, -1 unknown); raises MapError
    (also for an origin orientation that is not a unit quaternion)."""
    info = msg.info
    try:
        yaw = unit_quaternion_yaw(info.origin.orientation, "map origin orientation")
    except MessageError as exc:
        raise MapError(str(exc)) from None
    origin = (info.origin.position.x, info.origin.position.y, yaw)
    return OccupancyMap.from_grid_values(np.asarray(msg.data, dtype=np.int8), info.width, info.height,
                                         info.resolution, origin, msg.header.frame_id or "map")


def map_to_grid(occ: OccupancyMap, stamp=None) -> OccupancyGrid:
    """OccupancyGrid message of an OccupancyMap (0 free, 100 occupied, -1 unknown)."""
    msg = OccupancyGrid()
    msg.header.frame_id = occ.frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    info = MapMetaData()
    info.resolution = float(occ.resolution)
    info.width, info.height = occ.width, occ.height
    info.origin.position.x, info.origin.position.y = occ.origin[0], occ.origin[1]
    info.origin.orientation = yaw_to_quaternion(occ.origin[2])
    msg.info = info
    msg.data = array.array('b', occ.to_grid_values().tobytes())  # fast path for int8[]
    return msg
