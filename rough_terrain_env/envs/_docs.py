"""Docstring sections shared by every task (Gymnasium's outline)."""

ACTION_SPACE = """
    ## Action Space

    ``Box(-1, 1, (2,), float32)``:

    | index | action | through |
    |---|---|---|
    | 0 | drive / brake u | ESC and DC motor, or the wheel-lock brake (below) |
    | 1 | steering u | servo command u · 0.45 rad, rate-limited servo, Ackermann linkage |

    Drive with ``drive="throttle"`` (default): the motor torque τ_stall (u - ω/ω₀), clipped
    to ±τ_stall at the open differential, in four quadrants (u < 0 brakes through the motor,
    then reverses). With ``drive="lock_brake"``: u >= 0 is throttle, u < 0 locks the rear
    wheels (the wheel-lock brake of thesis section 4.2.1).

    An action is held for one control period (20 ms at the default 50 Hz; the physics
    substeps, 2 ms for braking and turning and 1 ms for the sharp-edged obstacles, are
    hidden). Values outside [-1, 1] are clipped; NaN, infinite or wrongly shaped
    actions raise ``ValueError``.
"""

OBSERVATION_SPACE = """
    ## Observation Space

    ``Box(low, high, (27 + rows * cols,), float32)``: 67 entries with the default 8 x 5 height
    scan, each clipped to its bounds; names in ``env.observation_names``.

    | index | observation | unit | bounds |
    |---|---|---|---|
    | 0-2 | CG velocity, body axes (x forward, y left, z up) | m/s | ±20 |
    | 3 | roll | rad | ±π |
    | 4 | pitch | rad | ±π/2 |
    | 5-7 | angular velocity, body axes | rad/s | ±50 |
    | 8-10 | accelerometer, body axes (a) | m/s² | ±39.24 |
    | 11-14 | wheel spin rates FL, FR, RL, RR | rad/s | ±400 |
    | 15-18 | suspension compression from static, FL, FR, RL, RR | m | ±0.1 |
    | 19 | steering servo angle | rad | ±1.2 |
    | 20 | obstacle range (b) | m | [-5, 10] |
    | 21 | obstacle's left edge y minus the CG's y (c) | m | ±10 |
    | 22 | obstacle's right edge y minus the CG's y (c) | m | ±10 |
    | 23-24 | path target in body axes (d) | m | ±10 |
    | 25 | heading error (d) | rad | ±π |
    | 26 | time since the hand-over / time limit | 1 | [0, 1] |
    | 27- | height scan (e) | m | ±0.5 |

    (a) The Crossbow CXL04M3 and 12-bit logger chain of Tables A.6-A.7 (100 Hz low-pass, ±4 g,
    200 Hz samples), the latest sample; ±196.2 m/s² with ``saturation`` off.
    (b) The obstacle's leading edge minus the robot's front (the front wheels' leading edge),
    along x. (c) ±10 for an obstacle spanning the path. (d) Turning: the nominal path point of
    the next control instant, and the nominal heading minus the heading; other tasks: 0 and the
    offset to the start line, and minus the yaw. (e) Terrain height minus the height under the
    CG on a heading-aligned grid ahead: rows 0.2-1.6 m ahead, columns -0.3..0.3 m, left first.

    With ``sensor_noise=True`` the accelerometer adds its 10 mg rms (Table A.6) and the other
    channels Gaussian noise: velocity 0.05 m/s, angles 0.01 rad, rates 0.02 rad/s, wheel speeds
    0.5 rad/s, suspension 0.5 mm, steering 5 mrad, scan 5 mm.
"""

COMMON_END = """
    Every task also ends (``terminated``, a failure) on a rollover (the body's up axis more
    than 90° from vertical, section 4.2.2), a chassis strike, a spin (sideslip over 0.8 rad
    above 0.5 m/s) or the CG leaving the allowed area; it is ``truncated`` at the time limit,
    or when the integration diverges (``info["divergence"]`` holds the reason; the
    observation is the last valid state).
"""

INFO = """
    ## Info

    After ``reset``, ``info["sample"]`` holds what the episode drew: ``factors`` (the eleven
    Table 4.1 values by name), ``speed``, ``obstacle_range``, ``obstacle_width``,
    ``obstacle_offset``, ``turn_direction`` and ``terrain_seed``. Every call returns
    ``reward_terms`` ({term: value}, summing to the reward), ``end_reason``, ``is_success``,
    ``time``, ``distance``, ``heading_change`` and ``peak_g``; Turning adds ``path_error``
    (eq. 4.1), and a divergence ``divergence``.
"""

STARTING_STATE = """
    ## Starting State

    The robot is placed at the world origin heading +x at the approach speed with rolling
    wheels (static equilibrium on the plane under its wheels), runs straight for 0.1 s under
    the eq. 3.2 speed controller, and is then handed over to the agent. ``reset(seed=...)``
    fixes the terrain, the randomised parameters and the start (same seed, same bits);
    ``options`` can pin ``speed``, ``roughness`` (D), ``factors`` ({name: value}), ``params``
    ({"group.field": value}), ``obstacle_range``, ``obstacle_width``, ``obstacle_offset``,
    ``turn_direction`` and ``terrain_seed``.
"""

RANDOMIZATION = """
    ## Domain Randomisation

    ``randomization=normal_randomization(u)`` draws the eleven factors of Table 4.1 (body
    mass, body inertia scale, CG scale, wheel mass, wheel inertia scale, tire stiffness, tire
    damping, suspension stiffness, suspension damping scale, ground friction, terrain
    roughness D) from normals with σ = u·mean/3 (eq. 4.11), truncated to physical values;
    ``uniform_randomization()`` from the Sobol study's ±10 % ranges. Each episode gets a new
    fractal terrain with its D, or the same random draws (``fixed_terrain_seed``: common
    random numbers). The default is the nominal robot.
"""

ARGUMENTS = """
    ## Arguments

    ``gymnasium.make(ID, render_mode=None, control_hz=50, physics_dt=None, time_limit=None,
    randomization=None, params=None, sensor_noise=False, drive="throttle", scan=None,
    terrain=None, config=None)``; see :class:`~rough_terrain_env.envs.base.RoughTerrainEnv`.
    ``gymnasium.make_vec(ID, num_envs=N)`` builds the native vector environment
    (:class:`~rough_terrain_env.envs.vector.RoughTerrainVectorEnv`: Rust threads, NEXT_STEP
    autoreset) with the same arguments plus ``threads``.
"""

VERSION_HISTORY = """
    ## Version History

    * v0: initial version.
"""
