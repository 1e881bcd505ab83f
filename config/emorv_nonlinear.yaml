# The default vehicle (config/emorv.yaml, the same 18 keys and values) with nonlinear elements:
# tyres that lift off, bump and rebound stops, and a digressive damper with rebound harder
# than bound. `model: nonlinear` makes the elements apply (`linear`, the default, ignores them
# after checking them). Elements are per axle (both wheels together), SI units; every element
# key is optional and absent means the linear model's element.
#
# Signs (those of the linear model): suspension deflection = body point - unsprung, so
# + = extension (rebound), - = compression (bound); suspension force + = tension (the force
# pulling body and wheel together). Tables are written in that convention: the damper table
# is force (N, + in rebound) against deflection rate (m/s, + in rebound), through (0, 0);
# beyond the end points the end segments continue. Stop travels are one-way distances from
# static equilibrium (> 0). Tyre load + = compression, never below 0 with lift-off.
#
# REPRESENTATIVE values, like the rest of the vehicle. Write doubles with a decimal point.
/**:
  ros__parameters:
    vehicle:
      body_mass: 420.0                   # kg, sprung body mass m_b (without seat and driver)
      pitch_inertia: 260.0               # kg m^2, body pitch moment of inertia I about the CG
      cg_to_front_axle: 0.80             # m, a: body CG to front axle, horizontal
      cg_to_rear_axle: 0.70              # m, b: body CG to rear axle, horizontal
      seat_position: 0.10                # m, l_s: seat ahead of the body CG (negative = behind)
      seat_mass: 80.0                    # kg, m_s: seat cushion mass plus driver
      seat_stiffness: 30000.0            # N/m, k_s: seat cushion stiffness
      seat_damping: 900.0                # N s/m, c_s: seat cushion damping
      front_unsprung_mass: 60.0          # kg, m_1: front axle unsprung mass (wheels, hub motors)
      rear_unsprung_mass: 60.0           # kg, m_2: rear axle unsprung mass (wheels, hub motors)
      front_tire_stiffness: 180000.0     # N/m, k_t1: front axle tyre vertical stiffness
      rear_tire_stiffness: 180000.0      # N/m, k_t2: rear axle tyre vertical stiffness
      front_suspension_stiffness: 38000.0  # N/m, k_1: front axle suspension stiffness
      rear_suspension_stiffness: 42000.0   # N/m, k_2: rear axle suspension stiffness
      front_suspension_damping: 1800.0     # N s/m, c_1: front axle suspension damping (linear model)
      rear_suspension_damping: 2000.0      # N s/m, c_2: rear axle suspension damping (linear model)
      front_tire_damping: 0.0            # N s/m, c_t1: front tyre damping (optional, default 0)
      rear_tire_damping: 0.0             # N s/m, c_t2: rear tyre damping (optional, default 0)

      model: nonlinear                   # linear | nonlinear: whether the elements below apply

      # tyres: the total load cannot pull; the wheel leaves the road when the dynamic
      # compression in rebound exceeds the static one (static load / k_t = 16 mm here)
      front_tire_lift_off: true
      rear_tire_lift_off: true

      # bump stops: touch after 60 mm of compression from static equilibrium; force
      # k e + p e^2 at stop compression e (1.6 kN at 20 mm, 4.4 kN at 40 mm)
      front_bump_stop_travel: 0.06       # m
      front_bump_stop_stiffness: 50000.0   # N/m
      front_bump_stop_progression: 1500000.0   # N/m^2
      rear_bump_stop_travel: 0.06        # m
      rear_bump_stop_stiffness: 50000.0    # N/m
      rear_bump_stop_progression: 1500000.0    # N/m^2

      # rebound stops: touch after 70 mm of extension from static equilibrium (stiff, linear)
      front_rebound_stop_travel: 0.07    # m
      front_rebound_stop_stiffness: 150000.0   # N/m
      rear_rebound_stop_travel: 0.07     # m
      rear_rebound_stop_stiffness: 150000.0    # N/m

      # digressive dampers: at low speed bound 0.65 c and rebound 1.35 c of the linear
      # coefficient above (so their mean is c), half the slope beyond 0.2 m/s and less beyond
      # 0.5 m/s; rebound (+) harder than bound (-)
      front_damper_velocity: [-1.0, -0.5, -0.2, 0.0, 0.2, 0.5, 1.0]          # m/s
      front_damper_force: [-610.0, -410.0, -235.0, 0.0, 485.0, 850.0, 1250.0]  # N
      rear_damper_velocity: [-1.0, -0.5, -0.2, 0.0, 0.2, 0.5, 1.0]           # m/s
      rear_damper_force: [-680.0, -455.0, -260.0, 0.0, 540.0, 945.0, 1390.0]   # N

      # instead of a table, constant coefficients per direction (N s/m), e.g.
      #   front_damper_bound: 1170.0
      #   front_damper_rebound: 2430.0
      # and a progressive spring: dynamic spring force (N, + = extension) against deflection
      # (m), through (0, 0), rising (it replaces front_suspension_stiffness), e.g.
      #   front_spring_deflection: [-0.08, -0.04, 0.0, 0.08]
      #   front_spring_force: [-3800.0, -1520.0, 0.0, 3040.0]
