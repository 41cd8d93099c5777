# Vessel configuration: the one place for the vessel's numbers (SPEC §2, §4; paper Table 2).
# SI units throughout: kg, kg m^2, N, N m, m, s, rad.

# 3-DOF model of the "real" vessel the plant simulator integrates (Table 2, real plant row).
real_plant:
  m11: 153.65   # kg, surge mass incl. added mass
  m22: 204.35   # kg, sway mass incl. added mass
  m33: 18.2     # kg m^2, yaw inertia incl. added inertia
  Xu: -40.3     # kg/s, linear surge damping
  Xuu: -67.26   # kg/m, quadratic surge damping
  Yv: -30.54    # kg/s
  Yvv: -70.25   # kg/m
  Nr: -10.71    # kg m^2/s
  Nrr: -5.59    # kg m^2

# The controller's nominal model: deliberately different from the plant (Table 2, nominal row).
nominal_model:
  m11: 141.85
  m22: 197.75
  m33: 15.6
  Xu: -45.6
  Xuu: -67.26
  Yv: -29.54
  Yvv: -73.85
  Nr: -10.71
  Nrr: -5.59

# Two fixed stern thrusters (not in the paper; SPEC §4 defaults).
# tau_u = T_l + T_r, tau_r = arm * (T_r - T_l)  (REP-103: yaw counter-clockwise positive).
thrusters:
  arm: 0.5          # m, lateral distance of each thruster from the centre line
  min_thrust: -50.0 # N, healthy lower bound (reverse)
  max_thrust: 100.0 # N, healthy upper bound

# Hull footprint for collision checks and map inflation.
hull:
  radius: 1.0          # m, radius of the circle enclosing the hull
  safety_margin: 2.0   # m, extra clearance the planner keeps from obstacles

# Planning model bounds (SPEC §2, eq. 6-8; the paper gives no numbers).
planning:
  v_max: 1.0        # m/s, forward speed (no reverse: v >= 0)
  w_max: 0.3        # rad/s, |yaw rate|
  a_min: -0.3       # m/s^2
  a_max: 0.3        # m/s^2
  alpha_min: -0.2   # rad/s^2
  alpha_max: 0.2    # rad/s^2
