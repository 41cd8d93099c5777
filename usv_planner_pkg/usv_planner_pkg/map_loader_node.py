"""map_loader: loads a chart (usv_core.maps.url.load_map_url), publishes it on /map (latched) and
serves /get_map (nav_msgs/srv/GetMap) and /load_map (usv_interfaces/srv/LoadMap).

/map carries the RAW chart (the planner inflates it itself, the plant checks the hull circle on
it). With `publish_inflated`, the same map inflated by the vessel's hull radius + safety margin goes on
/map_inflated (latched, for display). A failed /load_map keeps the current map and answers with
the error code and message; a failed `map_url` at start refuses to start (exit 1).
"""
from __future__ import annotations

import dataclasses

from nav_msgs.msg import OccupancyGrid
from nav_msgs.srv import GetMap
from rclpy.node import Node

from usv_common.map_msgs import map_to_grid
from usv_common.node_main import run_node
from usv_common.params import declare_config, vessel_config_param
from usv_common.qos import LATCHED
from usv_common.sampled_clock import SampledSimClock
from usv_core.maps.enc import ChartWindow, EncOptions
from usv_core.maps.errors import (MapDataError, MapError, MapMetadataError, MapNotFoundError,
                                  MapTooLargeError, MapUrlError, MapWindowError)
from usv_core.maps.inflation import inflate
from usv_core.maps.url import DEFAULT_MAP_URL, LoadedMap, load_map_url
from usv_core.params import param
from usv_core.vessel import load_vessel_config
from usv_interfaces.srv import LoadMap

NAME = "map_loader"

#: The one mapping from typed map errors to LoadMap result codes (most specific first).
_ERROR_CODES = (
    (MapNotFoundError, LoadMap.Response.MAP_DOES_NOT_EXIST),
    (MapDataError, LoadMap.Response.INVALID_MAP_DATA),
    (MapMetadataError, LoadMap.Response.INVALID_MAP_METADATA),
    (MapWindowError, LoadMap.Response.INVALID_WINDOW),
    (MapTooLargeError, LoadMap.Response.MAP_TOO_LARGE),
    (MapUrlError, LoadMap.Response.INVALID_URL),
)


@dataclasses.dataclass(frozen=True)
class MapLoaderSettings:
    map_url: str = param(DEFAULT_MAP_URL, "Map to load at start: benchmark:<seed> | "
                         "benchmark:<clutter|corridor|maze>:<seed> | scenario:<name|path>[?options] | <cell>.000[?options] | <map>.yaml (empty = "
                         "none until /load_map)")
    enc_resolution: float = param(2.0, "ENC cells (.000 URLs): grid resolution", unit="m/cell",
                                  lo=0.01, hi=1000.0)
    enc_safety_depth: float = param(1.0, "ENC cells: depth areas whose shallowest depth DRVAL1 is "
                                    "below this are obstacles", unit="m", lo=-20.0, hi=1000.0)
    enc_point_obstacle_radius: float = param(5.0, "ENC cells: radius of the disc around a point "
                                             "rock / wreck / obstruction", unit="m", lo=0.0,
                                             hi=1000.0)
    enc_line_obstacle_width: float = param(2.0, "ENC cells: width of a line structure (pier, "
                                           "breakwater)", unit="m", lo=0.0, hi=1000.0)
    enc_window: tuple[float, ...] = param((), "ENC cells: window [south, west, north, east] (empty = "
                                          "the cell's whole coverage)", unit="deg")
    vessel_config: str = vessel_config_param("its hull radius + safety margin inflate /map_inflated")
    publish_inflated: bool = param(True, "Also publish the map inflated by the vessel's hull radius "
                                   "+ safety margin on /map_inflated (display; the planner keeps "
                                   "the same clearance)")


#: Everything the node declares: (config class, parameter-name prefix).
PARAMETERS = ((MapLoaderSettings, ""),)


class MapLoaderNode(Node):
    """Holds the current map and its messages; every load goes through `_try_load`."""

    def __init__(self, **kwargs):
        super().__init__(NAME, **kwargs)
        self._sim_clock = SampledSimClock(self)  # stamps: the latest /clock, read on demand
        s = declare_config(self, MapLoaderSettings)
        self.hull = load_vessel_config(s.vessel_config or None).hull
        self.publish_inflated = s.publish_inflated
        if s.enc_window and len(s.enc_window) != 4:
            raise MapWindowError(f"parameter enc_window must be [] or [south, west, north, east], "
                                 f"got {list(s.enc_window)}")
        self.enc_defaults = EncOptions(
            resolution=s.enc_resolution, safety_depth=s.enc_safety_depth,
            point_obstacle_radius=s.enc_point_obstacle_radius,
            line_obstacle_width=s.enc_line_obstacle_width,
            window=ChartWindow.from_bounds(*s.enc_window) if s.enc_window else None)
        url = s.map_url

        self.current: LoadedMap | None = None
        self._grid: OccupancyGrid | None = None
        self._map_pub = self.create_publisher(OccupancyGrid, "/map", LATCHED)
        self._inflated_pub = (self.create_publisher(OccupancyGrid, "/map_inflated", LATCHED)
                              if self.publish_inflated else None)
        if url:
            loaded = load_map_url(url, enc_defaults=self.enc_defaults)  # at start: errors refuse
            self._install(loaded)
        else:
            self.get_logger().warn("no map_url: /map stays empty until /load_map")
        self.create_service(GetMap, "/get_map", self._on_get_map)
        self.create_service(LoadMap, "/load_map", self._on_load_map)

    # --- the one place where map errors become result codes -----------------------------------------
    def _try_load(self, url: str) -> tuple[int, str, LoadedMap | None]:
        try:
            return LoadMap.Response.RESULT_SUCCESS, "", load_map_url(url, enc_defaults=self.enc_defaults)
        except MapError as exc:
            code = next((c for cls, c in _ERROR_CODES if isinstance(exc, cls)),
                        LoadMap.Response.UNDEFINED_FAILURE)
            return code, str(exc), None
        except Exception as exc:  # noqa: BLE001 - the node must survive any bad request
            self.get_logger().error(f"unexpected error loading {url!r}: {exc!r}")
            return LoadMap.Response.UNDEFINED_FAILURE, f"unexpected error: {exc!r}", None

    # --- callbacks ----------------------------------------------------------------------------------
    def _on_load_map(self, request: LoadMap.Request, response: LoadMap.Response) -> LoadMap.Response:
        try:
            code, msg, loaded = self._try_load(request.map_url)
            if loaded is not None:
                self._install(loaded)
                response.map = self._grid
            else:
                self.get_logger().warn(f"/load_map {request.map_url!r} failed (code {code}): {msg}; "
                                       f"keeping {self.current.url if self.current else 'no map'}")
            response.error_code, response.error_msg = code, msg
        except Exception as exc:  # noqa: BLE001 - e.g. a failure while publishing
            self.get_logger().error(f"/load_map {request.map_url!r}: {exc!r}")
            response.error_code = LoadMap.Response.UNDEFINED_FAILURE
            response.error_msg = f"unexpected error: {exc!r}"
        return response

    def _on_get_map(self, _request: GetMap.Request, response: GetMap.Response) -> GetMap.Response:
        if self._grid is None:
            self.get_logger().warn("/get_map: no map loaded yet; returning an empty map")
        else:
            response.map = self._grid
        return response

    # --- helpers ------------------------------------------------------------------------------------
    def _install(self, loaded: LoadedMap) -> None:
        """Make `loaded` the current map and publish it (and its inflated copy)."""
        stamp = self._sim_clock.now().to_msg()
        grid = map_to_grid(loaded.map, stamp)
        grid.info.map_load_time = stamp
        inflated = None
        if self._inflated_pub is not None:
            inflated = map_to_grid(inflate(loaded.map, self.hull.radius, self.hull.safety_margin), stamp)
            inflated.info.map_load_time = stamp
        self.current, self._grid = loaded, grid
        where = ""
        if loaded.projection is not None:
            where = f"; map (0, 0) = lat {loaded.projection.lat0:.6f}, lon {loaded.projection.lon0:.6f}"
        self.get_logger().info(f"/map: {loaded.url} -> {loaded.description}{where}, "
                               f"{100.0 * loaded.map.blocked.mean():.1f} % blocked")
        self._map_pub.publish(grid)
        if inflated is not None:
            self._inflated_pub.publish(inflated)

    def destroy_node(self) -> None:
        self._sim_clock.destroy()
        super().destroy_node()


def main(args=None):
    return run_node(MapLoaderNode, NAME, args)


if __name__ == "__main__":
    raise SystemExit(main())
