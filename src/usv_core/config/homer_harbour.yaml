# Default harbour scenario: the S2 case (paper Figs. 6-7, Dalian port: a 2000 x 1500 m window,
# start [250, 100], goal [1560, 260]) on a real chart, NOAA ENC US5AK5SI (Homer Harbor, Alaska,
# 1:12,000, edition 1, 2024-10-03). The Homer Spit crosses the window from the west and north
# edges to its tip near map (1180, 700); the start lies south-west of the spit in Kachemak Bay,
# the goal north-east of it off the small-boat harbour, so every path rounds the spit's tip.
#
# Map frame: local tangent plane (ENU, WGS-84) at the window's south-west corner; x east,
# y north, metres. Read by usv_core.maps.scenario (map_loader default, planner S2, mission S5).
name: homer_harbour
chart: ../data/enc/US5AK5SI/US5AK5SI.000   # relative to this file
window:
  origin_lat: 59.5935     # deg, south-west corner = map (0, 0)
  origin_lon: -151.4285   # deg
  width: 2000.0           # m, east
  height: 1500.0          # m, north
resolution: 2.0           # m per cell
safety_depth: 1.0         # m: depth areas whose shallowest depth DRVAL1 < this are obstacles
point_obstacle_radius: 5.0  # m, disc around a charted rock, wreck, obstruction or dolphin
line_obstacle_width: 2.0    # m, width of a pier, breakwater or float drawn as a line
start:                    # south-west of the spit, heading east
  x: 250.0                # m
  y: 150.0                # m
  yaw: 0.0                # rad (ENU, counter-clockwise from east)
  lat: 59.594846          # deg (the same point; checked to agree within 1 m)
  lon: -151.424074
goal:                     # north-east of the spit, off the small-boat harbour entrance
  x: 1000.0
  y: 1250.0
  lat: 59.604719
  lon: -151.410790
goal_radius: 10.0         # m
