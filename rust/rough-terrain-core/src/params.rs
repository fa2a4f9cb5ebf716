//! The robot's parameter set: the one source of truth for every number of the model.
//!
//! Defaults come from D. Golda, *Modeling and Analysis of High-Speed Mobile Robots Operating on
//! Rough Terrain* (MIT): Table 3.1 and Tables A.1-A.7. Each field says where its number comes
//! from. Values that the thesis does not give are marked **ASSUMPTION** with the argument for
//! the choice.
//!
//! Frames: the vehicle (body) frame has x forward, y to the left, z up (ISO 8855), origin at the
//! body's centre of mass (CG_b of figure 2.1). All quantities are SI.
//!
//! Parameters can be read and written by dotted name (`"suspension.stiffness"`) through
//! [`RobotParams::get`] and [`RobotParams::set`]; loaded from and saved to JSON; and checked by
//! [`RobotParams::validate`], which names the offending field and value.

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::{
    check_finite, check_non_negative, check_open_interval, check_positive, Result, SimError,
};

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.81;

/// Midpoint-displacement passes of the study terrain (sections 4.3-4.4): 257 x 257 points.
/// **ASSUMPTION**: the thesis gives neither grid nor amplitude; 3.1 cm spacing resolves the
/// 0.122 m wheel with four cells across its diameter.
pub const STUDY_TERRAIN_ITERATIONS: u32 = 8;

/// Side of the square study terrain, m: a stop from 4 m/s takes about 3 m, a turn about 5 m.
pub const STUDY_TERRAIN_SIZE: f64 = 8.0;

/// Full width σ of the study terrain's first-pass noise (eq. 2.3), m. **ASSUMPTION**, chosen
/// against the thesis's own result: with it the turning study's 99 % path-error interval at
/// u = 0.02 is figure 4.14's asymptote (0.055 m/m); a smaller amplitude narrows it. The
/// braking band departs for another cause, the locked-rear yaw instability, not the amplitude
/// (docs/validation.md's scorecard measures both).
pub const STUDY_TERRAIN_AMPLITUDE: f64 = 0.05;

/// Robot body (sprung mass, all suspension components lumped in; section 2.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyParams {
    /// Body mass without wheels, kg. Table A.1: 2.31 kg.
    pub mass: f64,
    /// Inertia tensor about the CG in the vehicle frame, kg·m².
    ///
    /// Eq. A.6 gives the tensor in the thesis's measurement axes, in which the *first* axis is
    /// transverse (0.0220) and the *second* longitudinal (0.0065): Table 3.1 names 0.0065 the
    /// longitudinal and 0.022 the transverse moment. With thesis axes (x_t right, y_t forward,
    /// z_t up; **ASSUMPTION**, the thesis's figure 3.2 is not reproduced in the text) the vehicle
    /// frame is x = y_t, y = -x_t, z = z_t, so J_v = R J_t Rᵀ maps the off-diagonal entries
    /// (x_t y_t) -0.0002 -> (x y) +0.0002, (y_t z_t) 0.0030 -> (x z) 0.0030 and
    /// (x_t z_t) 0.0022 -> (y z) -0.0022. Row-major.
    pub inertia: [[f64; 3]; 3],
    /// CG distance ahead of the rear axle, m. Table A.2, coordinate b = 0.122 m.
    pub cg_b: f64,
    /// CG height above the wheel centres at static equilibrium, m. Table A.2, h = 0.12 m
    /// (the CG then stands r + h = 0.181 m above flat ground).
    pub cg_h: f64,
    /// Lateral CG offset from the centre line (positive left), m.
    ///
    /// **ASSUMPTION** 0. Table A.2 gives c = 0.067 m measured by eq. A.1 from one axle tip;
    /// a centred CG would then need an axle tip-to-tip width of 0.134 m, which the robot's
    /// 0.30 m width and 0.066 m wide wheels rule out, and the thesis does not say from which
    /// side c is taken. A centred CG is the reading consistent with the robot's symmetry.
    pub cg_lateral: f64,
}

/// Geometry the thesis does not tabulate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryParams {
    /// Wheelbase L, m.
    ///
    /// **ASSUMPTION** 0.25 m. The robot is a 1/10 off-the-shelf RC truck, 0.30 x 0.30 m body
    /// (Table 3.1); 1/10 trucks have 0.25-0.29 m wheelbases, and with b = 0.122 m a 0.25 m
    /// wheelbase puts 51 % of the body weight on the rear axle, the near-even split such
    /// chassis are built for.
    pub wheelbase: f64,
    /// Track (wheel centre to wheel centre), m.
    ///
    /// **ASSUMPTION** 0.24 m: track plus one 0.066 m wheel width gives the 0.30 m width of
    /// Table 3.1.
    pub track: f64,
}

/// One wheel (all four are alike; Table 3.1, Tables A.1 and A.7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelParams {
    /// Mass of one wheel, kg. Table A.1: 0.196 kg.
    pub mass: f64,
    /// Unloaded radius, m. Table 3.1: 0.061 m.
    pub radius: f64,
    /// Width, m. Table 3.1: 0.066 m.
    pub width: f64,
    /// Axial (spin) moment of inertia, kg·m². Table 3.1 / eq. A.7: 0.0004.
    pub spin_inertia: f64,
    /// Transverse moment of inertia, kg·m². Table 3.1 / eq. A.7: 0.0003.
    pub transverse_inertia: f64,
}

/// Tire: vertical compliance and ground friction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TireParams {
    /// Linear vertical stiffness normal to the contact patch, N/m. Table 3.1: 6000
    /// (Table A.4 measured 5344 and 6183).
    pub stiffness: f64,
    /// Linear vertical damping, N·s/m. Table 3.1: 18 (Table A.5 measured 17.3 and 18.9).
    pub damping: f64,
    /// Peak tire-ground friction coefficient μ at the nominal load (Table 4.1's "ground
    /// friction"). Section 3.4 sets μ = 1.0 for the validation runs. The Magic Formula's
    /// friction scaling is set so that its peak equals this value.
    pub friction: f64,
}

/// Independent spring-damper suspension, one per wheel, acting along the body z axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuspensionParams {
    /// Effective linear stiffness at the wheel, N/m. Table 3.1: 500.
    pub stiffness: f64,
    /// Linear damping coefficient, N·s/m. Table 3.1: 41 (force 41 v + 74.1 v|v|, v the
    /// compression rate).
    pub damping_linear: f64,
    /// Quadratic damping coefficient, N·s²/m². Table 3.1: 74.1. Written v|v| so that the
    /// force opposes the motion in rebound too (Table 3.1 writes v², which would push the
    /// wheel in rebound).
    pub damping_quadratic: f64,
    /// Travel available in compression beyond static equilibrium, m.
    ///
    /// **ASSUMPTION** 0.027 m: a 1/10 truck's 40 mm stroke with the usual one third of it
    /// taken as static sag.
    pub travel_compression: f64,
    /// Travel available in extension (droop) below static equilibrium, m.
    /// **ASSUMPTION** 0.013 m (the rest of the 40 mm stroke).
    pub travel_extension: f64,
    /// Stiffness of the bump and droop stops beyond the travel limits, N/m.
    /// **ASSUMPTION** 2e4 N/m: 40x the spring, stiff enough to stop the wheel in a few mm
    /// at the peak loads of the bump runs, soft enough for a 2 ms step (ω dt = 0.64).
    pub stop_stiffness: f64,
    /// Damping of the stops, N·s/m. **ASSUMPTION** 60 N·s/m (about critical for the wheel
    /// mass on the stop spring).
    pub stop_damping: f64,
}

/// Rear-wheel drive: DC motor through an open differential (section 3.2.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveParams {
    /// Stall torque of the motor referred to the differential output (sum over both rear
    /// wheels), N·m. **ASSUMPTION** 0.8 N·m: a 540-size brushed motor (about 0.07 N·m stall
    /// at 7.2 V through the speed control's current limit) and a 1/10 truck's ~12:1 overall
    /// ratio. It about matches what the rear tires transmit at μ = 1 (0.9 N·m), so the robot
    /// accelerates near the traction limit without lifting its front wheels (with 1.2 N·m the
    /// P-controlled robot wheelies and flips backwards at the validation bump).
    pub stall_torque: f64,
    /// No-load wheel speed, rad/s. **ASSUMPTION** 150 rad/s: 9.2 m/s free-running at
    /// r = 0.061 m, in line with the 7.4 m/s top run of section 3.5.1.
    pub no_load_speed: f64,
    /// Gain K of the saturated proportional speed controller (eq. 3.2), N·m per m/s.
    /// **ASSUMPTION** 2.0: saturates for speed errors over 0.6 m/s.
    pub speed_gain: f64,
    /// Saturation τ_max of eq. 3.2, N·m (both wheels together). **ASSUMPTION** equal to the
    /// stall torque: the thesis limits it by "the maximum output of the electric motor".
    pub max_torque: f64,
    /// Gain of the wheel-locking brake controller (section 4.2.1: a proportional controller
    /// drives the rear wheels' angular velocity to zero), N·m·s/rad per wheel.
    /// **ASSUMPTION** 0.5: with 0.0004 kg·m² spin inertia the wheel's time constant is 0.8 ms.
    pub brake_gain: f64,
    /// Largest brake torque per wheel, N·m. **ASSUMPTION** 2.0: well above the 0.5 N·m a
    /// rear tire can transmit, so the wheels lock.
    pub max_brake_torque: f64,
}

/// Front steering: servo through an Ackermann linkage (section 3.2.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteeringParams {
    /// Largest steering angle of the virtual centre wheel, rad.
    /// **ASSUMPTION** 0.45 rad (26°), typical of 1/10 trucks.
    pub max_angle: f64,
    /// Servo first-order time constant, s. **ASSUMPTION** 0.04 s.
    pub servo_time_constant: f64,
    /// Servo rate limit, rad/s. **ASSUMPTION** 6.5 rad/s: a standard servo's 0.16 s / 60°.
    pub servo_rate_limit: f64,
}

/// Chassis collision shape: a box under the body, for chassis-terrain strikes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChassisParams {
    /// Half length of the collision box, m. Table 3.1: the body is 0.30 m long.
    pub half_length: f64,
    /// Half width of the collision box, m. **ASSUMPTION** 0.08 m: the chassis tub between
    /// the wheels.
    pub half_width: f64,
    /// Ground clearance of the box's underside at static equilibrium on flat ground, m.
    /// **ASSUMPTION** 0.04 m, typical of 1/10 trucks.
    pub ground_clearance: f64,
    /// Contact stiffness of the chassis against rigid terrain, N/m. **ASSUMPTION** 2e4.
    pub contact_stiffness: f64,
    /// Contact damping, N·s/m. **ASSUMPTION** 100.
    pub contact_damping: f64,
    /// Sliding friction of the ABS shell on the ground. **ASSUMPTION** 0.4.
    pub contact_friction: f64,
}

/// Accelerometer and logger: Crossbow CXL04M3 (Table A.6) read by a Pace XR440-M (Table A.7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccelerometerParams {
    /// Input range, g. Table A.6: ±4 g (section 3.5.2 saturates the simulation at 40 m/s²).
    pub range_g: f64,
    /// Noise, g rms. Table A.6: 10 mg rms.
    pub noise_rms_g: f64,
    /// Bandwidth (upper corner), Hz. Table A.6: DC-100 Hz.
    pub bandwidth_hz: f64,
    /// Sensitivity, V/g. Table A.6: 500 mV/g.
    pub sensitivity_v_per_g: f64,
    /// Logger resolution, bits. Table A.7: 12.
    pub adc_bits: u32,
    /// Logger input span, V. **ASSUMPTION** 5 V (0-5 V input; the sensor's ±4 g at 500 mV/g
    /// about a 2.5 V zero fills 0.5-4.5 V), so one count is 5/4096 V = 2.44 mg.
    pub adc_span_v: f64,
    /// Sampling rate, Hz. Table A.7: 200 Hz.
    pub sample_rate_hz: f64,
    /// Mount point in the vehicle frame relative to the CG, m. **ASSUMPTION** 0.04 m above
    /// the CG on the sensor frame of section 3.2.1.
    pub mount: [f64; 3],
}

/// The unmodelled effects: what a real 1/10-scale robot has and the nominal model lacks, as
/// switchable model extensions (the sim-to-real diagnosis names which one explains a log).
///
/// One sub-group per effect. Every field is 0 by default, which is the nominal model bit for
/// bit (each hook in the physics is skipped at 0). The table [`UNMODELLED_EFFECTS`] is the
/// registry: per effect its kind, description and physics, and per parameter its unit, the
/// magnitude a real 1/10 robot plausibly has, and its bounds; the argument for each magnitude
/// is the doc comment of the field here. `crate::unmodelled` holds the physics.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UnmodelledParams {
    /// Drive: the thesis's real drive law (section 3.3), a trigger held still.
    pub constant_throttle: ConstantThrottleParams,
    /// Drive: radio and speed-control latency of the throttle command.
    pub drive_latency: DriveLatencyParams,
    /// Drive: the battery's internal resistance against the motor's.
    pub battery_sag: BatterySagParams,
    /// Drive: bearing and gear friction on each wheel's spin.
    pub drivetrain_drag: DrivetrainDragParams,
    /// Chassis: aerodynamic drag at the CG.
    pub aero_drag: AeroDragParams,
    /// Chassis: Coulomb friction in each damper.
    pub damper_friction: DamperFrictionParams,
    /// Chassis: free play in each spring seat about the static point.
    pub suspension_free_play: SuspensionFreePlayParams,
    /// Chassis: a rising-rate spring in compression.
    pub progressive_spring: ProgressiveSpringParams,
    /// Chassis: a steering trim error.
    pub steering_offset: SteeringOffsetParams,
    /// Tire: rolling resistance moment on the spin.
    pub rolling_resistance: RollingResistanceParams,
    /// Tire: a stiffening vertical tire.
    pub tire_stiffening: TireStiffeningParams,
    /// Tire: radial runout of each wheel.
    pub wheel_out_of_round: WheelOutOfRoundParams,
    /// Terrain: compliance of an obstacle's surface.
    pub obstacle_compliance: ObstacleComplianceParams,
    /// Terrain: compliance of the ground everywhere.
    pub ground_compliance: GroundComplianceParams,
    /// Sensor: the accelerometer's true position off its declared mount.
    pub accel_lever_arm: AccelLeverArmParams,
    /// Sensor: the accelerometer's axes rotated from the body's.
    pub accel_misalignment: AccelMisalignmentParams,
    /// Sensor: zero-g offsets of the accelerometer's axes.
    pub accel_bias: AccelBiasParams,
    /// Sensor: a compliant sensor mount.
    pub mount_resonance: MountResonanceParams,
    /// Sensor: the chain's true bandwidth.
    pub sensor_bandwidth: SensorBandwidthParams,
}

/// The eq. 3.2 speed hold replaced, in part or in full, by the trigger held at the throttle
/// that gives the target speed in steady state on flat ground.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConstantThrottleParams {
    /// Blend m in [0, 1]: torque = (1 - m) speed control + m motor(u_ff). Default magnitude
    /// 1, from the thesis (section 3.3): "the tele-operated mobile robot is commanded a fixed
    /// drive torque through the experiment by maintaining a set position of the control
    /// trigger", while its simulations hold the speed with eq. 3.2.
    pub blend: f64,
}

/// A transport delay of the drive command.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DriveLatencyParams {
    /// Delay from the command to the motor, s. Default magnitude 0.02 s, **ASSUMPTION**: a
    /// hobby radio refreshes the receiver's servo pulse once per 20 ms frame (the standard
    /// 50 Hz PPM/PWM frame of the thesis era), so a trigger change waits up to a frame, and the
    /// speed control's input filter and PWM update add a few ms: about one frame in all.
    pub delay: f64,
}

/// Supply sag under load.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BatterySagParams {
    /// Ratio ρ of the battery's internal resistance to the motor circuit's, as the fractional
    /// sag of the supply at full current: τ = τ_stall (u - ω/ω₀) / (1 + |u| ρ). Default
    /// magnitude 0.15, **ASSUMPTION**: the robot's "quad D-size battery pack" (section 3.2.1),
    /// four cells of 5-10 mΩ plus leads and connector, about 0.04 Ω, against the 0.25-0.3 Ω
    /// of a brushed 540 motor's armature, brushes and the speed control's switches.
    pub fraction: f64,
}

/// Drag torques on each wheel's spin (all four wheels alike).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DrivetrainDragParams {
    /// Coulomb drag per wheel, N·m, with a smooth sign of the spin rate. Default magnitude
    /// 0.004 N·m, **ASSUMPTION**: bearing, seal and gear-mesh friction of a hobby drivetrain;
    /// over the four wheels it resists like a rolling-resistance coefficient of 0.9 %
    /// (4 · 0.004 / 0.061 m = 0.26 N of the robot's 30 N weight).
    pub coulomb: f64,
    /// Viscous drag per wheel, N·m·s/rad. Default magnitude 2e-5 N·m·s/rad, **ASSUMPTION**:
    /// grease and gear oil churning; 1.3e-3 N·m a wheel at 4 m/s (65 rad/s), a third of the
    /// Coulomb part.
    pub viscous: f64,
}

/// Aerodynamic drag.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AeroDragParams {
    /// Drag area C_d A, m², of the force ½ ρ C_d A |v| v at the CG (ρ =
    /// `unmodelled::AIR_DENSITY`). Default magnitude 0.03 m², **ASSUMPTION**: a bluff body
    /// (C_d about 0.8-1) of the robot's 0.30 m width (Table 3.1) and about 0.12 m of shell
    /// and wheels in height. 0.29 N at 4 m/s, 1 % of the weight: it barely shows.
    pub cda: f64,
}

/// Coulomb friction in the dampers.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DamperFrictionParams {
    /// Friction force of each damper at the wheel, N, with a smooth sign of the travel rate.
    /// Default magnitude 0.8 N, **ASSUMPTION**: the O-ring shaft seal and bushing of a hobby
    /// oil-bath shock (section 3.2.1's "oil-bath dashpots") break away at a few N at the
    /// shaft, about 1 N at the wheel through the linkage; a tenth of the 7.6 N static wheel
    /// load.
    pub force: f64,
}

/// Free play in the spring seats.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SuspensionFreePlayParams {
    /// Half width of the dead band about the static point, m: inside ±gap the spring force
    /// stays at its static value. Default magnitude 0.001 m, **ASSUMPTION**: the pin and
    /// ball-cup slop of a hobby four- or five-bar linkage (section 3.2.1), about ±1 mm at the
    /// wheel.
    pub gap: f64,
}

/// A progressive (rising-rate) spring.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProgressiveSpringParams {
    /// Rise β of the stiffness over the compression travel: k (1 + β s / travel_compression)
    /// for s > 0 beyond static, so the static equilibrium is unchanged. Default magnitude 0.5,
    /// **ASSUMPTION**: hobby coil-overs with the usual rising linkage ratio stiffen by about
    /// half over the bump travel; the thesis linearised its measured torque curves (figures
    /// A.5-A.8) to the 500 N/m of Table 3.1.
    pub beta: f64,
}

/// A steering trim error.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SteeringOffsetParams {
    /// Angle added to the servo's (centre wheel's) angle before the linkage, rad, positive to
    /// the left. Default magnitude 0.01 rad, **ASSUMPTION**: a transmitter trim and servo
    /// saver centred by eye, about 0.5°; a straight run drifts by a few cm per metre.
    pub angle: f64,
}

/// Rolling resistance of the tires (neglected in the thesis, section 2.2).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RollingResistanceParams {
    /// Coefficient f_r of the moment -f_r F_z r sign(Ω) on each wheel's spin, with a smooth
    /// sign. Default magnitude 0.02, **ASSUMPTION**: "deformable rubber tires mounted on stiff,
    /// plastic rims" (section 3.2.1) with foam inserts on a hard floor; car tires have 0.01-0.015,
    /// hobby tires, thicker and softer for their load, more.
    pub coefficient: f64,
}

/// Reference deflection d_ref of [`TireStiffeningParams`], m: a sixth of the 0.061 m radius,
/// where a hobby tire's foam insert is well compressed (impacts reach 5-25 mm).
pub const TIRE_STIFFENING_REFERENCE: f64 = 0.01;

/// A stiffening tire.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TireStiffeningParams {
    /// γ of F_z = k d (1 + γ d / d_ref), d_ref = [`TIRE_STIFFENING_REFERENCE`]. Default
    /// magnitude 0.3, **ASSUMPTION**: a foam insert stiffens as it compresses; 30 % above the
    /// linear force at 10 mm. The thesis's two measurements (Table A.4: 5344 and 6183 N/m)
    /// already differ by 15 %.
    pub gamma: f64,
}

/// Phases φ_i of the runout of [`WheelOutOfRoundParams`], rad, in wheel order (FL, FR, RL,
/// RR): 0, π/2, π/4, 3π/4, so that the four wheels' high points excite heave, pitch and roll
/// alike (phases a quarter turn apart in wheel order would cancel the heave and the roll).
pub const RUNOUT_PHASES: [f64; 4] = [
    0.0,
    std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_4,
    3.0 * std::f64::consts::FRAC_PI_4,
];

/// Out-of-round wheels.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WheelOutOfRoundParams {
    /// Radial runout e, m: wheel i meets the ground with the radius r0 + e cos(θ_i + φ_i), θ_i
    /// its spin angle and φ_i = [`RUNOUT_PHASES`]. Default magnitude 0.0005 m, **ASSUMPTION**:
    /// tires glued onto moulded rims over a foam insert run out by 0.3-1 mm.
    pub runout: f64,
}

/// A compliant obstacle.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObstacleComplianceParams {
    /// Compliance c, m/N, of the obstacle's surface in series with the tire where the contact
    /// lies on an obstacle: k_eff = k_t / (1 + k_t c). Default magnitude 2e-5 m/N,
    /// **ASSUMPTION**: a board lying loose on the floor (section 3.5.2's bump) rocks and dents
    /// under the 30-60 N of an impact, as a 50 kN/m spring: the tire is 11 % softer on it.
    pub compliance: f64,
}

/// A compliant ground.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundComplianceParams {
    /// Compliance c, m/N, of the ground everywhere, in series with the tire (and with an
    /// obstacle's own): k_eff = k_t / (1 + k_t c). Structurally confounded with the tire
    /// stiffness on purpose. Default magnitude 1e-5 m/N, **ASSUMPTION**: a lab floor under
    /// vinyl or thin carpet, about 100 kN/m under a contact patch of a few cm².
    pub compliance: f64,
}

/// Accelerometer position error.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AccelLeverArmParams {
    /// Offset of the true mount from `accelerometer.mount` along body x, m. Default magnitude
    /// 0.02 m, **ASSUMPTION**: the CG is located by eq. A.1 and the sensor frame (section
    /// 3.2.1) by hand, each to a centimetre or two.
    pub dx: f64,
    /// Offset along body y, m. Default magnitude 0.01 m, **ASSUMPTION** (as `dx`).
    pub dy: f64,
    /// Offset along body z, m. Default magnitude -0.01 m, **ASSUMPTION** (as `dx`).
    pub dz: f64,
}

/// Accelerometer misalignment: the sensor's axes are the body's rotated by roll, then pitch,
/// then yaw (intrinsic z-y-x, as the body's own Euler angles).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AccelMisalignmentParams {
    /// Roll of the sensor axes, rad. Default magnitude 0.01 rad, **ASSUMPTION**: a sensor on a
    /// hand-built frame (section 3.2.1) sits within about 0.5-1° of the body axes.
    pub roll: f64,
    /// Pitch of the sensor axes, rad. Default magnitude 0.02 rad, **ASSUMPTION** (as `roll`;
    /// pitch mixes 0.2 m/s² of gravity into ax).
    pub pitch: f64,
    /// Yaw of the sensor axes, rad. Default magnitude 0.01 rad, **ASSUMPTION** (as `roll`).
    pub yaw: f64,
}

/// Accelerometer zero-g offsets.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AccelBiasParams {
    /// Offset of the x reading, m/s². Default magnitude 0.1 m/s² (10 mg), **ASSUMPTION**: the
    /// zero-g output of an analog accelerometer, zeroed on the bench, drifts by 10-20 mg with
    /// temperature and supply (Table A.6 lists no offset); the signs differ per axis.
    pub x: f64,
    /// Offset of the y reading, m/s². Default magnitude -0.1 m/s², **ASSUMPTION** (as `x`).
    pub y: f64,
    /// Offset of the z reading, m/s². Default magnitude 0.15 m/s², **ASSUMPTION** (as `x`).
    pub z: f64,
}

/// A compliant sensor mount: the base-excitation transmissibility
/// (2ζω s + ω²) / (s² + 2ζω s + ω²) on the specific force before the sensor's filter.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MountResonanceParams {
    /// Natural frequency of the mount, Hz (0: off, a rigid mount). Default magnitude 60 Hz,
    /// **ASSUMPTION**: the sensor block on the sensor frame of section 3.2.1 (plastic
    /// standoffs or foam tape) rings at 40-100 Hz, inside the sensor's 100 Hz band.
    pub frequency: f64,
    /// Damping ratio ζ of the mount. Default magnitude 0.15, **ASSUMPTION**: plastic and foam
    /// mounts are lightly damped, 0.05-0.2 (peak transmissibility about 3.5 at 0.15).
    pub damping: f64,
}

/// The sensor chain's true bandwidth.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorBandwidthParams {
    /// True -3 dB cutoff of the chain's low-pass, Hz, replacing `accelerometer.bandwidth_hz`
    /// (0: the nominal). Default magnitude 80 Hz, **ASSUMPTION**: Table A.6's "DC-100 Hz" is
    /// the nominal band; analog sensors set it with an RC whose capacitor tolerance is ±20 %.
    pub cutoff: f64,
}

/// Which part of the robot an unmodelled effect belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EffectKind {
    /// Motor, speed control, drivetrain.
    Drive,
    /// Body, suspension, steering.
    Chassis,
    /// Tires and wheels.
    Tire,
    /// The ground and the obstacles.
    Terrain,
    /// The measurement chain (changes no dynamics).
    Sensor,
}

/// One parameter of an unmodelled effect (a row of [`UNMODELLED_EFFECTS`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectParam {
    /// Name within the effect; the dotted path is `unmodelled.<effect>.<name>`.
    pub name: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// The magnitude a real 1/10-scale robot plausibly has (argued at the field).
    pub default: f64,
    /// Smallest value allowed.
    pub min: f64,
    /// Largest value allowed.
    pub max: f64,
    /// Where the default comes from: a citation or ASSUMPTION, in short (the argument is the
    /// field's doc comment).
    pub source: &'static str,
}

/// One unmodelled effect of the registry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectSpec {
    /// Name, also the field of [`UnmodelledParams`].
    pub name: &'static str,
    /// Which part of the robot.
    pub kind: EffectKind,
    /// What it is.
    pub description: &'static str,
    /// Its physics in one line.
    pub physics: &'static str,
    /// Its parameters; all at 0 is the nominal model.
    pub params: &'static [EffectParam],
}

const fn param(
    name: &'static str,
    unit: &'static str,
    default: f64,
    min: f64,
    max: f64,
    source: &'static str,
) -> EffectParam {
    EffectParam {
        name,
        unit,
        default,
        min,
        max,
        source,
    }
}

/// Number of effects in the registry.
pub const NUM_UNMODELLED_EFFECTS: usize = 19;

/// Number of parameters over all effects of the registry.
pub const NUM_UNMODELLED_PARAMS: usize = 27;

/// The registry of unmodelled effects, the one source for their names, kinds, units, default
/// magnitudes and bounds.
pub static UNMODELLED_EFFECTS: [EffectSpec; NUM_UNMODELLED_EFFECTS] = [
    EffectSpec {
        name: "constant_throttle",
        kind: EffectKind::Drive,
        description: "The trigger held at the throttle that gives the target speed in steady \
                      state on flat ground, instead of the eq. 3.2 speed hold",
        physics: "tau = (1 - m) tau_eq3.2 + m tau_motor(u_ff), u_ff the flat-ground steady \
                  throttle for v_des",
        params: &[param(
            "blend",
            "1",
            1.0,
            0.0,
            1.0,
            "thesis section 3.3: the real robot ran at a set trigger position",
        )],
    },
    EffectSpec {
        name: "drive_latency",
        kind: EffectKind::Drive,
        description: "Radio frame and speed-control delay of the drive command",
        physics: "the command reaches the motor `delay` later (a delay line at the integrator \
                  step)",
        params: &[param(
            "delay",
            "s",
            0.02,
            0.0,
            0.2,
            "ASSUMPTION: one 20 ms radio frame plus the ESC's update",
        )],
    },
    EffectSpec {
        name: "battery_sag",
        kind: EffectKind::Drive,
        description: "The battery's internal resistance against the motor's: less torque at \
                      high current",
        physics: "tau = tau_stall (u - w / w0) / (1 + |u| rho)",
        params: &[param(
            "fraction",
            "1",
            0.15,
            0.0,
            2.0,
            "ASSUMPTION: a quad D-size pack (0.04 ohm) against a 540 motor circuit",
        )],
    },
    EffectSpec {
        name: "drivetrain_drag",
        kind: EffectKind::Drive,
        description: "Bearing, seal and gear friction on each wheel's spin",
        physics: "tau = -(c_coulomb sgn_s(Omega) + c_viscous Omega) on every wheel",
        params: &[
            param(
                "coulomb",
                "N m",
                0.004,
                0.0,
                0.1,
                "ASSUMPTION: a hobby drivetrain, 0.9 % of the weight as rolling drag",
            ),
            param(
                "viscous",
                "N m s/rad",
                2.0e-5,
                0.0,
                1.0e-3,
                "ASSUMPTION: grease and gear oil churning",
            ),
        ],
    },
    EffectSpec {
        name: "aero_drag",
        kind: EffectKind::Chassis,
        description: "Aerodynamic drag of the body",
        physics: "F = -1/2 rho_air CdA |v| v at the CG (body axes)",
        params: &[param(
            "cda",
            "m^2",
            0.03,
            0.0,
            0.2,
            "ASSUMPTION: a bluff 0.30 x 0.12 m body, Cd about 0.8-1",
        )],
    },
    EffectSpec {
        name: "damper_friction",
        kind: EffectKind::Chassis,
        description: "Coulomb (seal) friction in each damper",
        physics: "F = -F_c sgn_s(s_dot) in each suspension, its slope through the implicit \
                  treatment of stiff damping",
        params: &[param(
            "force",
            "N",
            0.8,
            0.0,
            5.0,
            "ASSUMPTION: an O-ring shaft seal of a hobby oil-bath shock",
        )],
    },
    EffectSpec {
        name: "suspension_free_play",
        kind: EffectKind::Chassis,
        description: "Free play in each spring seat about the static point",
        physics: "spring force = k (deadband(s, gap) + preload): no change inside +-gap",
        params: &[param(
            "gap",
            "m",
            0.001,
            0.0,
            0.005,
            "ASSUMPTION: pin and ball-cup slop of a hobby linkage",
        )],
    },
    EffectSpec {
        name: "progressive_spring",
        kind: EffectKind::Chassis,
        description: "A rising-rate spring in compression beyond static",
        physics: "stiffness k (1 + beta s / travel_compression) for s > 0",
        params: &[param(
            "beta",
            "1",
            0.5,
            0.0,
            5.0,
            "ASSUMPTION: hobby coil-overs on a rising linkage ratio",
        )],
    },
    EffectSpec {
        name: "steering_offset",
        kind: EffectKind::Chassis,
        description: "A steering trim error: the wheels' straight ahead is off the command's",
        physics: "centre-wheel angle = servo angle + offset, through the Ackermann linkage",
        params: &[param(
            "angle",
            "rad",
            0.01,
            -0.1,
            0.1,
            "ASSUMPTION: trim and servo saver centred by eye",
        )],
    },
    EffectSpec {
        name: "rolling_resistance",
        kind: EffectKind::Tire,
        description: "Rolling resistance of the tires (neglected in section 2.2)",
        physics: "moment -f_r F_z r sgn_s(Omega) on each wheel's spin",
        params: &[param(
            "coefficient",
            "1",
            0.02,
            0.0,
            0.2,
            "ASSUMPTION: hobby rubber tires with foam inserts on a hard floor",
        )],
    },
    EffectSpec {
        name: "tire_stiffening",
        kind: EffectKind::Tire,
        description: "A vertical tire stiffness that grows with deflection",
        physics: "F_z = k d (1 + gamma d / d_ref), d_ref = 0.01 m",
        params: &[param(
            "gamma",
            "1",
            0.3,
            0.0,
            5.0,
            "ASSUMPTION: a compressing foam insert",
        )],
    },
    EffectSpec {
        name: "wheel_out_of_round",
        kind: EffectKind::Tire,
        description: "Radial runout of each wheel",
        physics: "contact radius r0 + e cos(theta_i + phi_i), theta_i the spin angle, phi_i \
                  = 0, pi/2, pi/4, 3 pi/4",
        params: &[param(
            "runout",
            "m",
            0.0005,
            0.0,
            0.003,
            "ASSUMPTION: glued hobby tires on moulded rims",
        )],
    },
    EffectSpec {
        name: "obstacle_compliance",
        kind: EffectKind::Terrain,
        description: "Compliance of an obstacle's surface in series with the tire",
        physics: "k_eff = k_t / (1 + k_t c) where the contact lies on an obstacle",
        params: &[param(
            "compliance",
            "m/N",
            2.0e-5,
            0.0,
            5.0e-4,
            "ASSUMPTION: a loose board on the floor, about 50 kN/m",
        )],
    },
    EffectSpec {
        name: "ground_compliance",
        kind: EffectKind::Terrain,
        description: "Compliance of the ground everywhere (confounded with the tire stiffness)",
        physics: "k_eff = k_t / (1 + k_t c) at every contact",
        params: &[param(
            "compliance",
            "m/N",
            1.0e-5,
            0.0,
            5.0e-4,
            "ASSUMPTION: a lab floor under vinyl or thin carpet, about 100 kN/m",
        )],
    },
    EffectSpec {
        name: "accel_lever_arm",
        kind: EffectKind::Sensor,
        description: "The accelerometer's true position off its declared mount",
        physics: "f at mount + r: adds w x (w x r) + wdot x r",
        params: &[
            param(
                "dx",
                "m",
                0.02,
                -0.1,
                0.1,
                "ASSUMPTION: CG and sensor located by hand to 1-2 cm",
            ),
            param("dy", "m", 0.01, -0.1, 0.1, "ASSUMPTION: as dx"),
            param("dz", "m", -0.01, -0.1, 0.1, "ASSUMPTION: as dx"),
        ],
    },
    EffectSpec {
        name: "accel_misalignment",
        kind: EffectKind::Sensor,
        description: "The accelerometer's axes rotated from the body's",
        physics: "f_sensor = R(roll, pitch, yaw)^T f_body (intrinsic z-y-x)",
        params: &[
            param(
                "roll",
                "rad",
                0.01,
                -0.2,
                0.2,
                "ASSUMPTION: a hand-built sensor frame, 0.5-1 deg",
            ),
            param("pitch", "rad", 0.02, -0.2, 0.2, "ASSUMPTION: as roll"),
            param("yaw", "rad", 0.01, -0.2, 0.2, "ASSUMPTION: as roll"),
        ],
    },
    EffectSpec {
        name: "accel_bias",
        kind: EffectKind::Sensor,
        description: "Zero-g offsets of the accelerometer's axes",
        physics: "reading + b per axis, before the filter",
        params: &[
            param(
                "x",
                "m/s^2",
                0.1,
                -2.0,
                2.0,
                "ASSUMPTION: 10-20 mg drift of an analog sensor's zero",
            ),
            param("y", "m/s^2", -0.1, -2.0, 2.0, "ASSUMPTION: as x"),
            param("z", "m/s^2", 0.15, -2.0, 2.0, "ASSUMPTION: as x"),
        ],
    },
    EffectSpec {
        name: "mount_resonance",
        kind: EffectKind::Sensor,
        description: "A compliant sensor mount",
        physics: "(2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2) on the specific force before \
                  the sensor's filter",
        params: &[
            param(
                "frequency",
                "Hz",
                60.0,
                0.0,
                1000.0,
                "ASSUMPTION: a sensor block on standoffs or foam tape, 40-100 Hz",
            ),
            param(
                "damping",
                "1",
                0.15,
                0.0,
                2.0,
                "ASSUMPTION: plastic and foam mounts, 0.05-0.2",
            ),
        ],
    },
    EffectSpec {
        name: "sensor_bandwidth",
        kind: EffectKind::Sensor,
        description: "The chain's true -3 dB cutoff instead of the nominal 100 Hz",
        physics: "the chain's Butterworth low-pass at `cutoff` (0: accelerometer.bandwidth_hz)",
        params: &[param(
            "cutoff",
            "Hz",
            80.0,
            0.0,
            1000.0,
            "ASSUMPTION: an RC band edge of +-20 % tolerance",
        )],
    },
];

impl UnmodelledParams {
    /// The value of `effect`'s parameter `param` (names of [`UNMODELLED_EFFECTS`]).
    pub fn value(&self, effect: &str, param: &str) -> Option<f64> {
        let mut copy = self.clone();
        copy.value_mut(effect, param).map(|v| *v)
    }

    /// The slot of `effect`'s parameter `param`.
    pub fn value_mut(&mut self, effect: &str, param: &str) -> Option<&mut f64> {
        Some(match (effect, param) {
            ("constant_throttle", "blend") => &mut self.constant_throttle.blend,
            ("drive_latency", "delay") => &mut self.drive_latency.delay,
            ("battery_sag", "fraction") => &mut self.battery_sag.fraction,
            ("drivetrain_drag", "coulomb") => &mut self.drivetrain_drag.coulomb,
            ("drivetrain_drag", "viscous") => &mut self.drivetrain_drag.viscous,
            ("aero_drag", "cda") => &mut self.aero_drag.cda,
            ("damper_friction", "force") => &mut self.damper_friction.force,
            ("suspension_free_play", "gap") => &mut self.suspension_free_play.gap,
            ("progressive_spring", "beta") => &mut self.progressive_spring.beta,
            ("steering_offset", "angle") => &mut self.steering_offset.angle,
            ("rolling_resistance", "coefficient") => &mut self.rolling_resistance.coefficient,
            ("tire_stiffening", "gamma") => &mut self.tire_stiffening.gamma,
            ("wheel_out_of_round", "runout") => &mut self.wheel_out_of_round.runout,
            ("obstacle_compliance", "compliance") => &mut self.obstacle_compliance.compliance,
            ("ground_compliance", "compliance") => &mut self.ground_compliance.compliance,
            ("accel_lever_arm", "dx") => &mut self.accel_lever_arm.dx,
            ("accel_lever_arm", "dy") => &mut self.accel_lever_arm.dy,
            ("accel_lever_arm", "dz") => &mut self.accel_lever_arm.dz,
            ("accel_misalignment", "roll") => &mut self.accel_misalignment.roll,
            ("accel_misalignment", "pitch") => &mut self.accel_misalignment.pitch,
            ("accel_misalignment", "yaw") => &mut self.accel_misalignment.yaw,
            ("accel_bias", "x") => &mut self.accel_bias.x,
            ("accel_bias", "y") => &mut self.accel_bias.y,
            ("accel_bias", "z") => &mut self.accel_bias.z,
            ("mount_resonance", "frequency") => &mut self.mount_resonance.frequency,
            ("mount_resonance", "damping") => &mut self.mount_resonance.damping,
            ("sensor_bandwidth", "cutoff") => &mut self.sensor_bandwidth.cutoff,
            _ => return None,
        })
    }

    /// Checks every effect parameter against the registry's bounds (finite, within
    /// [min, max]); the error names the dotted path (`unmodelled.drive_latency.delay`) and the
    /// value.
    pub fn validate(&self) -> Result<()> {
        for e in &UNMODELLED_EFFECTS {
            for p in e.params {
                let v = self
                    .value(e.name, p.name)
                    .expect("every registry row has a field (tested)");
                if !(v.is_finite() && v >= p.min && v <= p.max) {
                    return Err(SimError::invalid(
                        format!("unmodelled.{}.{}", e.name, p.name),
                        v,
                        format!(
                            "must be finite and lie in [{}, {}] {}",
                            p.min, p.max, p.unit
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Every parameter's value, in registry order (effect by effect, parameter by parameter).
    pub fn values(&self) -> [f64; NUM_UNMODELLED_PARAMS] {
        let mut out = [0.0; NUM_UNMODELLED_PARAMS];
        let rows = UNMODELLED_EFFECTS
            .iter()
            .flat_map(|e| e.params.iter().map(move |p| (e.name, p.name)));
        for (slot, (e, p)) in out.iter_mut().zip(rows) {
            *slot = self
                .value(e, p)
                .expect("every registry row has a field (tested)");
        }
        out
    }

    /// Whether every effect is off (all parameters 0): the nominal model.
    pub fn is_nominal(&self) -> bool {
        *self == Self::default()
    }
}

/// The full parameter set of the robot.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotParams {
    /// Body mass properties.
    pub body: BodyParams,
    /// Wheelbase and track.
    pub geometry: GeometryParams,
    /// Wheel mass properties and size.
    pub wheel: WheelParams,
    /// Tire compliance and friction.
    pub tire: TireParams,
    /// Suspension.
    pub suspension: SuspensionParams,
    /// Drivetrain and controllers.
    pub drive: DriveParams,
    /// Steering.
    pub steering: SteeringParams,
    /// Chassis collision shape.
    pub chassis: ChassisParams,
    /// Accelerometer and logger.
    pub accelerometer: AccelerometerParams,
    /// Unmodelled effects, all off (0) by default: the nominal model. Optional in JSON (a
    /// missing group is all 0), so parameter files written before it still load.
    #[serde(default)]
    pub unmodelled: UnmodelledParams,
}

impl Default for BodyParams {
    fn default() -> Self {
        Self {
            mass: 2.31,
            inertia: [
                [0.0065, 0.0002, 0.0030],
                [0.0002, 0.0220, -0.0022],
                [0.0030, -0.0022, 0.0230],
            ],
            cg_b: 0.122,
            cg_h: 0.12,
            cg_lateral: 0.0,
        }
    }
}

impl Default for GeometryParams {
    fn default() -> Self {
        Self {
            wheelbase: 0.25,
            track: 0.24,
        }
    }
}

impl Default for WheelParams {
    fn default() -> Self {
        Self {
            mass: 0.196,
            radius: 0.061,
            width: 0.066,
            spin_inertia: 0.0004,
            transverse_inertia: 0.0003,
        }
    }
}

impl Default for TireParams {
    fn default() -> Self {
        Self {
            stiffness: 6000.0,
            damping: 18.0,
            friction: 1.0,
        }
    }
}

impl Default for SuspensionParams {
    fn default() -> Self {
        Self {
            stiffness: 500.0,
            damping_linear: 41.0,
            damping_quadratic: 74.1,
            travel_compression: 0.027,
            travel_extension: 0.013,
            stop_stiffness: 2.0e4,
            stop_damping: 60.0,
        }
    }
}

impl Default for DriveParams {
    fn default() -> Self {
        Self {
            stall_torque: 0.8,
            no_load_speed: 150.0,
            speed_gain: 2.0,
            max_torque: 0.8,
            brake_gain: 0.5,
            max_brake_torque: 2.0,
        }
    }
}

impl Default for SteeringParams {
    fn default() -> Self {
        Self {
            max_angle: 0.45,
            servo_time_constant: 0.04,
            servo_rate_limit: 6.5,
        }
    }
}

impl Default for ChassisParams {
    fn default() -> Self {
        Self {
            half_length: 0.15,
            half_width: 0.08,
            ground_clearance: 0.04,
            contact_stiffness: 2.0e4,
            contact_damping: 100.0,
            contact_friction: 0.4,
        }
    }
}

impl Default for AccelerometerParams {
    fn default() -> Self {
        Self {
            range_g: 4.0,
            noise_rms_g: 0.010,
            bandwidth_hz: 100.0,
            sensitivity_v_per_g: 0.5,
            adc_bits: 12,
            adc_span_v: 5.0,
            sample_rate_hz: 200.0,
            mount: [0.0, 0.0, 0.04],
        }
    }
}

impl RobotParams {
    /// Total mass M = m_v + 4 m_t, kg.
    pub fn total_mass(&self) -> f64 {
        self.body.mass + 4.0 * self.wheel.mass
    }

    /// Static normal load of one wheel averaged over the four, N (the Magic Formula's nominal
    /// load FNOMIN for the robot: M g / 4 = 7.59 N at the defaults).
    pub fn mean_static_wheel_load(&self) -> f64 {
        self.total_mass() * GRAVITY / 4.0
    }

    /// Checks every field; the error names the first offending field and its value.
    pub fn validate(&self) -> Result<()> {
        let b = &self.body;
        check_positive("body.mass", b.mass)?;
        for (i, row) in b.inertia.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                check_finite(&format!("body.inertia[{i}][{j}]"), *v)?;
            }
        }
        for i in 0..3 {
            for j in 0..i {
                if b.inertia[i][j] != b.inertia[j][i] {
                    return Err(SimError::invalid(
                        format!("body.inertia[{i}][{j}]"),
                        b.inertia[i][j],
                        format!(
                            "the inertia tensor must be symmetric ([{j}][{i}] is {})",
                            b.inertia[j][i]
                        ),
                    ));
                }
            }
        }
        if !is_positive_definite(&b.inertia) {
            return Err(SimError::invalid(
                "body.inertia",
                format!("{:?}", b.inertia),
                "must be positive definite and satisfy the triangle inequalities",
            ));
        }
        check_positive("geometry.wheelbase", self.geometry.wheelbase)?;
        check_positive("geometry.track", self.geometry.track)?;
        check_open_interval("body.cg_b", b.cg_b, 0.0, self.geometry.wheelbase)?;
        check_positive("body.cg_h", b.cg_h)?;
        check_open_interval(
            "body.cg_lateral",
            b.cg_lateral,
            -0.5 * self.geometry.track,
            0.5 * self.geometry.track,
        )?;
        let w = &self.wheel;
        check_positive("wheel.mass", w.mass)?;
        check_positive("wheel.radius", w.radius)?;
        check_positive("wheel.width", w.width)?;
        check_positive("wheel.spin_inertia", w.spin_inertia)?;
        check_positive("wheel.transverse_inertia", w.transverse_inertia)?;
        let t = &self.tire;
        check_positive("tire.stiffness", t.stiffness)?;
        check_non_negative("tire.damping", t.damping)?;
        check_positive("tire.friction", t.friction)?;
        let s = &self.suspension;
        check_positive("suspension.stiffness", s.stiffness)?;
        check_non_negative("suspension.damping_linear", s.damping_linear)?;
        check_non_negative("suspension.damping_quadratic", s.damping_quadratic)?;
        check_positive("suspension.travel_compression", s.travel_compression)?;
        check_positive("suspension.travel_extension", s.travel_extension)?;
        check_positive("suspension.stop_stiffness", s.stop_stiffness)?;
        check_non_negative("suspension.stop_damping", s.stop_damping)?;
        let d = &self.drive;
        check_positive("drive.stall_torque", d.stall_torque)?;
        check_positive("drive.no_load_speed", d.no_load_speed)?;
        check_non_negative("drive.speed_gain", d.speed_gain)?;
        check_positive("drive.max_torque", d.max_torque)?;
        check_non_negative("drive.brake_gain", d.brake_gain)?;
        check_non_negative("drive.max_brake_torque", d.max_brake_torque)?;
        let st = &self.steering;
        check_open_interval("steering.max_angle", st.max_angle, 0.0, 1.2)?;
        check_positive("steering.servo_time_constant", st.servo_time_constant)?;
        check_positive("steering.servo_rate_limit", st.servo_rate_limit)?;
        let c = &self.chassis;
        check_positive("chassis.half_length", c.half_length)?;
        check_positive("chassis.half_width", c.half_width)?;
        check_positive("chassis.ground_clearance", c.ground_clearance)?;
        check_positive("chassis.contact_stiffness", c.contact_stiffness)?;
        check_non_negative("chassis.contact_damping", c.contact_damping)?;
        check_non_negative("chassis.contact_friction", c.contact_friction)?;
        let a = &self.accelerometer;
        check_positive("accelerometer.range_g", a.range_g)?;
        check_non_negative("accelerometer.noise_rms_g", a.noise_rms_g)?;
        check_positive("accelerometer.bandwidth_hz", a.bandwidth_hz)?;
        check_positive("accelerometer.sensitivity_v_per_g", a.sensitivity_v_per_g)?;
        if !(1..=24).contains(&a.adc_bits) {
            return Err(SimError::invalid(
                "accelerometer.adc_bits",
                a.adc_bits,
                "must lie in 1..=24",
            ));
        }
        check_positive("accelerometer.adc_span_v", a.adc_span_v)?;
        check_positive("accelerometer.sample_rate_hz", a.sample_rate_hz)?;
        for (i, v) in a.mount.iter().enumerate() {
            check_finite(&format!("accelerometer.mount[{i}]"), *v)?;
        }
        self.unmodelled.validate()
    }

    /// The parameter set as a JSON tree.
    pub fn to_value(&self) -> Value {
        serde_json::to_value(self).expect("RobotParams serialises")
    }

    /// Builds and validates a parameter set from a JSON tree (all fields required).
    pub fn from_value(value: Value) -> Result<Self> {
        let params: RobotParams = crate::error::from_json_value("robot parameters", value)?;
        params.validate()?;
        Ok(params)
    }

    /// Parses and validates JSON text.
    pub fn from_json(text: &str) -> Result<Self> {
        let value: Value = serde_json::from_str(text).map_err(|e| SimError::Parse {
            what: "robot parameters JSON".into(),
            detail: e.to_string(),
        })?;
        Self::from_value(value)
    }

    /// Pretty JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("RobotParams serialises")
    }

    /// Loads a JSON file.
    pub fn load(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Io {
            path: path.display().to_string(),
            detail: e.to_string(),
        })?;
        Self::from_json(&text)
    }

    /// Saves as a JSON file.
    pub fn save(&self, path: &std::path::Path) -> Result<()> {
        std::fs::write(path, self.to_json()).map_err(|e| SimError::Io {
            path: path.display().to_string(),
            detail: e.to_string(),
        })
    }

    /// Names of every scalar parameter, dotted (`"body.mass"`, `"body.inertia.0.1"`, ...).
    pub fn names(&self) -> Vec<String> {
        let mut out = Vec::new();
        collect_names(&self.to_value(), String::new(), &mut out);
        out
    }

    /// Reads one parameter by dotted name. Array entries are addressed by index
    /// (`"accelerometer.mount.2"`); a group name returns the whole group.
    pub fn get(&self, name: &str) -> Result<Value> {
        let tree = self.to_value();
        lookup(&tree, name)
            .cloned()
            .ok_or_else(|| SimError::UnknownField { field: name.into() })
    }

    /// Sets one parameter by dotted name, keeping its JSON type, and validates the result.
    /// On error `self` is left unchanged.
    pub fn set(&mut self, name: &str, value: Value) -> Result<()> {
        let mut tree = self.to_value();
        let slot = lookup_mut(&mut tree, name)
            .ok_or_else(|| SimError::UnknownField { field: name.into() })?;
        let kind_ok = match (&*slot, &value) {
            (Value::Number(_), Value::Number(_)) => true,
            (Value::Array(a), Value::Array(b)) => a.len() == b.len(),
            (Value::Object(_), Value::Object(_)) => true,
            (Value::Bool(_), Value::Bool(_)) => true,
            _ => false,
        };
        if !kind_ok {
            return Err(SimError::WrongType {
                field: name.into(),
                detail: format!("expected a value shaped like {slot}, got {value}"),
            });
        }
        *slot = value;
        let updated: RobotParams =
            serde_json::from_value(tree).map_err(|e| SimError::WrongType {
                field: name.into(),
                detail: e.to_string(),
            })?;
        updated.validate()?;
        *self = updated;
        Ok(())
    }

    /// Applies several overrides at once; all or nothing.
    pub fn with_overrides<'a, I>(&self, overrides: I) -> Result<Self>
    where
        I: IntoIterator<Item = (&'a str, Value)>,
    {
        let mut next = self.clone();
        for (name, value) in overrides {
            next.set(name, value)?;
        }
        Ok(next)
    }

    /// Sets a scalar parameter from an `f64`, rejecting NaN before anything else.
    pub fn set_f64(&mut self, name: &str, value: f64) -> Result<()> {
        if !value.is_finite() {
            return Err(SimError::invalid(name, value, "must be finite"));
        }
        let number = serde_json::Number::from_f64(value).expect("finite");
        self.set(name, Value::Number(number))
    }
}

fn collect_names(value: &Value, prefix: String, out: &mut Vec<String>) {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                let name = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                collect_names(v, name, out);
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                collect_names(v, format!("{prefix}.{i}"), out);
            }
        }
        _ => out.push(prefix),
    }
}

fn lookup<'a>(tree: &'a Value, name: &str) -> Option<&'a Value> {
    name.split('.').try_fold(tree, |node, key| match node {
        Value::Object(map) => map.get(key),
        Value::Array(items) => key.parse::<usize>().ok().and_then(|i| items.get(i)),
        _ => None,
    })
}

fn lookup_mut<'a>(tree: &'a mut Value, name: &str) -> Option<&'a mut Value> {
    name.split('.').try_fold(tree, |node, key| match node {
        Value::Object(map) => map.get_mut(key),
        Value::Array(items) => key
            .parse::<usize>()
            .ok()
            .and_then(move |i| items.get_mut(i)),
        _ => None,
    })
}

/// Positive definiteness (Sylvester) plus the triangle inequalities of principal moments.
fn is_positive_definite(j: &[[f64; 3]; 3]) -> bool {
    let m = nalgebra::Matrix3::from_fn(|r, c| j[r][c]);
    let eig = m.symmetric_eigenvalues();
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    a > 0.0 && b > 0.0 && c > 0.0 && a + b >= c && b + c >= a && a + c >= b
}

/// Impulse bump of the validation runs (section 3.5.2): a rectangular block lying across the
/// path, its top `height` above the ground over a `length` along the path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BumpParams {
    /// Height of the block, m.
    ///
    /// **ASSUMPTION** 0.025 m: a 1-inch (25 mm) wooden board, 89 mm wide, lying flat across the
    /// path (the sizes of figure 3.6 are not in the text). 25 mm is 0.41 of the wheel radius.
    /// A 2x4 (38 mm, 0.62 r) was tried first: with the lumped model's rigid corner the front
    /// wheels' impact at 2.9 and 3.7 m/s throws the robot over backwards, while section 3.5.2
    /// reports clean traverses at all three speeds; at 25 mm the runs succeed and the vertical
    /// peaks still saturate the ±4 g sensor at 2.9 and 3.7 m/s, as figures 3.11-3.12 show.
    pub height: f64,
    /// Length of the block along the path, m.
    ///
    /// **ASSUMPTION** 0.089 m: the board's 3.5 in face. Shorter than the 0.25 m wheelbase, so the
    /// front and the rear axle strike it one after the other (figure 3.10's two events).
    pub length: f64,
}

/// Ramp of the validation runs (section 3.5.3): a straight incline from the ground up to
/// `height` over `length` along the path, ending in a vertical drop-off back to the ground.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RampParams {
    /// Length of the incline along the path, m.
    ///
    /// **ASSUMPTION** 0.61 m: a 2 ft strip of fibre board (a quarter of a 4 x 8 ft sheet),
    /// laid from the floor onto a support. Longer than the 0.25 m wheelbase, so the whole
    /// robot pitches up onto the incline before the front wheels reach the edge.
    pub length: f64,
    /// Height of the incline's top edge, m.
    ///
    /// **ASSUMPTION** 0.10 m: slope 0.10/0.61 (9.3°), far below what μ = 1 traction climbs
    /// (tan 9.3° = 0.16), so the runs at 2.5-3.5 m/s reach the top at nearly constant speed.
    /// The board ends where it rests on its support, so the robot leaves the ramp over a
    /// vertical drop-off of the full 0.10 m: the geometry excites pitch twice (up onto the
    /// incline, then the drop), the "in-plane pitch dynamics" section 3.3 chose it for.
    pub height: f64,
}

/// Negative obstacle of section 3.5.1: a rectangular trench with vertical walls across the
/// path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DitchParams {
    /// Width of the trench along the path, m.
    ///
    /// **ASSUMPTION** 0.30 m, chosen with the depth so that the full model reproduces Table 3.2
    /// (success at 1.4 m/s, failure at 3.2 m/s, success at 7.4 m/s; `tests/ditch.rs`): wider than
    /// the 0.25 m wheelbase. A wheel leaving the near rim at speed v falls g (w/v)² / 2 before
    /// the far rim: 0.22 m at 1.4 m/s (it rolls to the bottom and climbs out), 43 mm at
    /// 3.2 m/s (more than the depth: the front wheels strike the far wall and the robot is
    /// thrown over, the failure of Table 3.2), 8 mm at 7.4 m/s (it flies across).
    pub width: f64,
    /// Depth of the trench, m.
    ///
    /// **ASSUMPTION** 0.035 m (0.57 r): a wheel at the bottom meets the far rim below its axle
    /// and climbs out at low speed; at 0.04 m it no longer does at 1.4 m/s. As section 3.5.1
    /// warns, the outcome is highly sensitive to the terrain model: the same scan puts the
    /// 3.2 m/s failure boundary between widths of 0.25 and 0.30 m.
    pub depth: f64,
}

/// Default sizes of the validation obstacles (sections 3.2-3.5). The thesis gives no sizes
/// (figure 3.6 is not in the text): every number is an **ASSUMPTION** argued at its field.
/// Obstacles span the path laterally (the runs were effectively planar, section 3.5).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleParams {
    /// Impulse bump.
    pub bump: BumpParams,
    /// Ramp with drop-off.
    pub ramp: RampParams,
    /// Negative obstacle (ditch).
    pub ditch: DitchParams,
}

impl Default for BumpParams {
    fn default() -> Self {
        Self {
            height: 0.025,
            length: 0.089,
        }
    }
}

impl Default for RampParams {
    fn default() -> Self {
        Self {
            length: 0.61,
            height: 0.10,
        }
    }
}

impl Default for DitchParams {
    fn default() -> Self {
        Self {
            width: 0.30,
            depth: 0.035,
        }
    }
}

impl ObstacleParams {
    /// Checks every size; the error names the first offending field (`bump.height`, ...) and
    /// its value.
    pub fn validate(&self) -> Result<()> {
        check_positive("bump.height", self.bump.height)?;
        check_positive("bump.length", self.bump.length)?;
        check_positive("ramp.length", self.ramp.length)?;
        check_positive("ramp.height", self.ramp.height)?;
        check_positive("ditch.width", self.ditch.width)?;
        check_positive("ditch.depth", self.ditch.depth)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn defaults_are_valid_and_match_the_thesis() {
        let p = RobotParams::default();
        p.validate().unwrap();
        assert_eq!(p.body.mass, 2.31);
        assert_eq!(p.wheel.mass, 0.196);
        // Table 3.1 gives the whole robot as 3.1 kg.
        assert!((p.total_mass() - 3.1).abs() < 0.01);
        // Table 3.1: longitudinal 0.0065, transverse 0.022, vertical 0.023.
        assert_eq!(p.body.inertia[0][0], 0.0065);
        assert_eq!(p.body.inertia[1][1], 0.022);
        assert_eq!(p.body.inertia[2][2], 0.023);
        assert!((p.mean_static_wheel_load() - 7.59).abs() < 0.01);
    }

    #[test]
    fn json_round_trip_is_exact() {
        let p = RobotParams::default();
        let q = RobotParams::from_json(&p.to_json()).unwrap();
        assert_eq!(p, q);
    }

    #[test]
    fn set_by_name_and_read_back() {
        let mut p = RobotParams::default();
        p.set("suspension.stiffness", json!(650.0)).unwrap();
        assert_eq!(p.suspension.stiffness, 650.0);
        p.set("accelerometer.mount.2", json!(0.05)).unwrap();
        assert_eq!(p.accelerometer.mount[2], 0.05);
        assert_eq!(p.get("suspension.stiffness").unwrap(), json!(650.0));
        assert!(p.names().contains(&"body.inertia.1.2".to_string()));
    }

    #[test]
    fn bad_values_name_field_and_value_and_leave_state_unchanged() {
        let mut p = RobotParams::default();
        let err = p.set("body.mass", json!(-1.0)).unwrap_err();
        assert!(err.to_string().contains("body.mass"), "{err}");
        assert!(err.to_string().contains("-1"), "{err}");
        assert_eq!(p, RobotParams::default());

        let err = p.set_f64("wheel.radius", f64::NAN).unwrap_err();
        assert!(err.to_string().contains("wheel.radius") && err.to_string().contains("NaN"));

        let err = p.set("body.nope", json!(1.0)).unwrap_err();
        assert_eq!(
            err,
            SimError::UnknownField {
                field: "body.nope".into()
            }
        );

        let err = p.set("tire.stiffness", json!("stiff")).unwrap_err();
        assert!(matches!(err, SimError::WrongType { .. }), "{err}");

        let err = p.set("body.cg_b", json!(0.3)).unwrap_err();
        assert!(err.to_string().contains("body.cg_b"), "{err}");
        assert_eq!(p, RobotParams::default());
    }

    #[test]
    fn unknown_keys_in_json_are_rejected() {
        let mut v = RobotParams::default().to_value();
        v["tire"]["grip"] = json!(2.0);
        let err = RobotParams::from_value(v).unwrap_err();
        assert!(err.to_string().contains("grip"), "{err}");
    }

    #[test]
    fn non_physical_inertia_is_rejected() {
        let mut p = RobotParams::default();
        let err = p.set("body.inertia.0.0", json!(0.1)).unwrap_err();
        assert!(err.to_string().contains("body.inertia"), "{err}");
    }
}
