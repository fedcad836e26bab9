//! The ant of MuJoCo's ant.xml rebuilt in rapier3d (z up, metres, seconds).
//!
//! A sphere torso (radius 0.25) carries four fixed hip segments (capsules of radius 0.08,
//! 0.283 long, at 45 degrees); each leg is a thigh (0.283) on a hip joint about z (+-30 deg) and a
//! shin (0.566) on an ankle joint about the horizontal axis across the leg. Density 5 (0.91 kg in
//! all), friction 1. The shin is built already bent 50 degrees down, the middle of ant.xml's ankle
//! range of 30..70 degrees, because joints start at coordinate 0 and ant.xml's zero pose (shins
//! level) lies outside that range; the ankle's limits are then +-20 degrees about the build pose.
//!
//! Control: each of the eight joints is a servo whose target the actions set across the joint's
//! range. MuJoCo-style torques were measured unstable in rapier (the links weigh 0.04-0.07 kg;
//! notes/ant-maze.md), so the servo is a joint spring toward the target, stiff enough that the
//! far end of the range asks for ant.xml's motor strength (150), with ant.xml's joint damping 1.
//!
//! Why multibody joints with springs (measured with examples/ant_probe.rs, zero actions, drift
//! of the torso over 900 steps after settling): rapier 0.36.1 integrates multibody joint springs
//! and damping implicitly in reduced coordinates, so they hold the ant still (0.0 mm) even at one
//! solver iteration; acceleration-based position motors on the same joints, solved as
//! constraints, crept 450 mm at 1 iteration, 79 mm at 2, 2 mm at 4 (and cost 2-3x more for
//! stillness); impulse joints with such motors sagged onto their limits (notes). The solver then
//! only has the contacts to resolve, and one iteration walks the expert's gait.

use rapier3d::prelude::*;

/// Torso sphere radius.
pub const TORSO_RADIUS: f32 = 0.25;
/// Capsule radius of every leg part.
pub const LEG_RADIUS: f32 = 0.08;
/// Length of the fixed hip segment and of the thigh (ant.xml: 0.2 * sqrt 2).
pub const THIGH_LENGTH: f32 = 0.282_842_7;
/// Length of the shin (0.4 * sqrt 2).
pub const SHIN_LENGTH: f32 = 0.565_685_4;
/// Density of every part (ant.xml's default: 5).
pub const DENSITY: f32 = 5.0;
/// Hip range, +- radians about the build pose.
pub const HIP_RANGE: f32 = 30.0 * std::f32::consts::PI / 180.0;
/// The ankle's build pose: the shin bent this far below level (the middle of 30..70 degrees).
pub const ANKLE_MID: f32 = 50.0 * std::f32::consts::PI / 180.0;
/// Ankle range, +- radians about the build pose.
pub const ANKLE_RANGE: f32 = 20.0 * std::f32::consts::PI / 180.0;
/// The servo's torque across the whole range of a joint (ant.xml's gear 150).
pub const MAX_FORCE: f32 = 150.0;
/// Joint damping (ant.xml's 1), integrated implicitly by the multibody solver.
pub const JOINT_DAMPING: f32 = 1.0;
/// The revolute joint's free coordinate in rapier's spatial layout (angular x).
const ANGULAR_DOF: usize = 3;

/// Stiffness of joint `j`'s servo spring: [`MAX_FORCE`] at the far end of its range from the
/// other end, so no target asks for more than ant.xml's motor strength.
fn stiffness(j: usize) -> f32 {
    let half = if j.is_multiple_of(2) { HIP_RANGE } else { ANKLE_RANGE };
    MAX_FORCE / (2.0 * half)
}
/// Torso height at the start: standing on its feet in the build pose (ant.xml drops the ant
/// from 0.75, which here sets it sliding as it lands).
pub const START_HEIGHT: f32 = 0.52;

/// Collision group of the ant's parts: they touch the world, not each other.
const ANT_GROUP: Group = Group::GROUP_1;
/// Collision group of the ground and the walls.
pub const WORLD_GROUP: Group = Group::GROUP_2;

/// Leg directions (x, y signs) in ant.xml's order: front left, front right, back, right back.
pub const LEG_SIGNS: [(f32, f32); 4] = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)];

/// Handles of the ant's bodies, colliders and joints in a physics world.
#[derive(Debug, Clone)]
pub struct AntBody {
    /// The torso.
    pub torso: RigidBodyHandle,
    /// Thighs, in leg order.
    pub thighs: [RigidBodyHandle; 4],
    /// Shins, in leg order.
    pub shins: [RigidBodyHandle; 4],
    /// Shin colliders (the feet), in leg order.
    pub feet: [ColliderHandle; 4],
    /// Joints in action order: hip 1, ankle 1, ..., hip 4, ankle 4.
    pub joints: [MultibodyJointHandle; 8],
    /// Each joint's axis in its parent's frame.
    axes: [Vector; 8],
}

fn ant_groups() -> InteractionGroups {
    InteractionGroups::new(ANT_GROUP, WORLD_GROUP, InteractionTestMode::And)
}

/// Adds the ant to `world` with its torso at (`x`, `y`, [`START_HEIGHT`]) turned `yaw` about z.
pub fn add_ant(world: &mut PhysicsWorld, x: f32, y: f32, yaw: f32) -> AntBody {
    let rot = Rotation::from_rotation_z(yaw);
    let origin = Vector::new(x, y, START_HEIGHT);
    let body = |p: Vector| {
        RigidBodyBuilder::dynamic().translation(origin + rot * p).rotation(rot.to_scaled_axis()).can_sleep(false)
    };
    let capsule = |a: Vector, b: Vector| {
        ColliderBuilder::capsule_from_endpoints(a, b, LEG_RADIUS)
            .density(DENSITY)
            .friction(1.0)
            .collision_groups(ant_groups())
    };
    let torso = world.insert_body(body(Vector::ZERO));
    world.insert_collider(
        ColliderBuilder::ball(TORSO_RADIUS).density(DENSITY).friction(1.0).collision_groups(ant_groups()),
        Some(torso),
    );
    let mut thighs = Vec::with_capacity(4);
    let mut shins = Vec::with_capacity(4);
    let mut feet = Vec::with_capacity(4);
    let mut joints = Vec::with_capacity(8);
    let mut axes = Vec::with_capacity(8);
    for (sx, sy) in LEG_SIGNS {
        let out = Vector::new(sx, sy, 0.0).normalize();
        let hip = out * THIGH_LENGTH;
        world.insert_collider(capsule(Vector::ZERO, hip), Some(torso));
        let thigh = world.insert_body(body(hip));
        world.insert_collider(capsule(Vector::ZERO, out * THIGH_LENGTH), Some(thigh));
        let knee = hip + out * THIGH_LENGTH;
        let shin = world.insert_body(body(knee));
        // Bent down: positive rotation about z x out turns `out` toward -z.
        let across = Vector::Z.cross(out);
        let down = Rotation::from_axis_angle(across, ANKLE_MID) * out;
        let foot = world.insert_collider(capsule(Vector::ZERO, down * SHIN_LENGTH), Some(shin));
        let motor = |j: RevoluteJointBuilder| j.contacts_enabled(false);
        let hip_joint = motor(RevoluteJointBuilder::new(Vector::Z).local_anchor1(hip).local_anchor2(Vector::ZERO))
            .limits([-HIP_RANGE, HIP_RANGE]);
        let ankle_joint =
            motor(RevoluteJointBuilder::new(across).local_anchor1(out * THIGH_LENGTH).local_anchor2(Vector::ZERO))
                .limits([-ANKLE_RANGE, ANKLE_RANGE]);
        joints.push(world.insert_multibody_joint(torso, thigh, hip_joint).expect("a tree of joints"));
        joints.push(world.insert_multibody_joint(thigh, shin, ankle_joint).expect("a tree of joints"));
        for (k, &handle) in joints[joints.len() - 2..].iter().enumerate() {
            let (multibody, link) = world.multibody_joints.get_mut(handle).expect("just inserted");
            let dof = multibody.link(link).expect("just inserted").assembly_id();
            multibody.damping_mut()[dof] = JOINT_DAMPING;
            let l = multibody.link_mut(link).expect("just inserted");
            l.joint.set_spring(ANGULAR_DOF, stiffness(k), 0.0);
        }
        axes.push(Vector::Z);
        axes.push(across);
        thighs.push(thigh);
        shins.push(shin);
        feet.push(foot);
    }
    AntBody {
        torso,
        thighs: thighs.try_into().expect("four legs"),
        shins: shins.try_into().expect("four legs"),
        feet: feet.try_into().expect("four legs"),
        joints: joints.try_into().expect("eight joints"),
        axes: axes.try_into().expect("eight joints"),
    }
}

impl AntBody {
    /// The parent and child body of joint `j`.
    fn bodies(&self, j: usize) -> (RigidBodyHandle, RigidBodyHandle) {
        let leg = j / 2;
        if j.is_multiple_of(2) {
            (self.torso, self.thighs[leg])
        } else {
            (self.thighs[leg], self.shins[leg])
        }
    }

    /// Joint `j`'s angle from its build pose (radians; the ankle's positive is more bent) and
    /// its angular velocity, from the two bodies' poses.
    pub fn joint_state(&self, world: &PhysicsWorld, j: usize) -> (f32, f32) {
        let (p, c) = self.bodies(j);
        let (parent, child) = (&world.bodies[p], &world.bodies[c]);
        let axis = parent.rotation() * self.axes[j];
        let relative = parent.rotation().inverse() * child.rotation();
        let (rel_axis, angle) = relative.to_axis_angle();
        let angle = if rel_axis.dot(self.axes[j]) < 0.0 { -angle } else { angle };
        let angle = if angle > std::f32::consts::PI { angle - 2.0 * std::f32::consts::PI } else { angle };
        let velocity = (child.angvel() - parent.angvel()).dot(axis);
        (angle, velocity)
    }

    /// Sets joint `j`'s target (radians from its build pose).
    pub fn set_target(&self, world: &mut PhysicsWorld, j: usize, target: f32) {
        if let Some((multibody, link)) = world.multibody_joints.get_mut(self.joints[j]) {
            if let Some(l) = multibody.link_mut(link) {
                l.joint.set_spring(ANGULAR_DOF, stiffness(j), target);
            }
        }
    }

    /// Half the range of joint `j`: actions in [-1, 1] map to +- this about the build pose.
    pub fn half_range(j: usize) -> f32 {
        if j.is_multiple_of(2) {
            HIP_RANGE
        } else {
            ANKLE_RANGE
        }
    }
}
