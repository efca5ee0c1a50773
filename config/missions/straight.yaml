# A short open-space mission (tests and a first hover check): 4 m forward, then 2 m left, slowly.
name: straight
id: 2
speed_limit: 2.0        # [m/s] below the vehicle's v_max
waypoint_radius: 0.5    # [m] intermediate waypoints count as passed within this
goal_radius: 0.3        # [m]
waypoints:
  - {p: [4.0, 0.0, 1.5]}
  - {p: [4.0, 2.0, 1.5]}
