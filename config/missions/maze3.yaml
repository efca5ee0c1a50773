# Mission for the default 3-wall maze of `tn world maze --walls 3` (corridor along +x, start at
# (1, 0, 1.5), walls at x = 2.5, 6.5, 10.5, each with one narrow tilted gap). World ENU [m].
name: maze3
id: 1
goal_radius: 0.3        # [m] the last waypoint counts as reached within this (and below stop speed)
waypoints:
  - {p: [12.0, 0.0, 1.5]}
