"""The PyBullet world: the AMOSII-like hexapod on a flat floor (MODEL.md §5, §6, §8).

One :class:`World` owns one PyBullet physics client (never the global default one), loads the
robot once and resets its state between runs. A control step applies position targets to the
18 leg joints (BJ held at 0), runs ``config.sim.substeps`` physics steps and returns an
:class:`Observation` whose foot contacts and power are averaged over those physics steps.
Disabled legs follow the damage mode (lifted, limp or locked) instead of their targets.
Seeded noise comes from ``numpy.random.default_rng(seed)``, so the same configuration and the same
targets give bit-identical observations.
"""
import contextlib
import math
import os
from dataclasses import dataclass

import numpy as np
import pybullet as p

from ..core.cpg import lifted_posture, stance_targets
from ..core.geometry import quaternion_to_rpy
from ..core.legs import ALL_JOINTS, LEGS, NUM_LEGS, check_leg
from ..core.paths import share_file
from .display import display_problem

DAMAGE_MODES = ('lifted', 'limp', 'locked')
GRAVITY = 9.81
START_CLEARANCE = 0.001     # m between the lowest sole and the floor when a run starts


@dataclass(frozen=True)
class Observation:
    """State after a control step (arrays are read-only)."""

    t: float                        # s since t = 0 (after settling)
    step: int                       # control steps since t = 0
    joint_positions: np.ndarray     # (19,) rad, order core.legs.ALL_JOINTS
    joint_velocities: np.ndarray    # (19,) rad/s
    joint_efforts: np.ndarray       # (19,) N m, applied motor torque at the last physics step
    contacts: np.ndarray            # (6,) N, LEGS order, foot normal force averaged over the step
    position: np.ndarray            # (3,) trunk centre (base link frame origin), m
    rpy: np.ndarray                 # (3,) roll, pitch, yaw, rad
    orientation: np.ndarray         # (4,) quaternion x y z w
    linear_velocity: np.ndarray     # (3,) of the trunk centre, m/s
    angular_velocity: np.ndarray    # (3,) rad/s
    power: float                    # sum_j |tau_j * omega_j| averaged over the physics steps, W
                                    # (NaN from a World made with measure_power=False)


def _real(values):
    """``values`` as a float array; TypeError unless they are real numbers (numpy would also take
    text such as '0.1', booleans, and complex numbers, dropping their imaginary part)."""
    array = np.asarray(values)
    if array.dtype.kind not in 'iuf':
        kind = {'U': 'text', 'S': 'text', 'b': 'boolean', 'c': 'complex'}.get(array.dtype.kind, 'non-numeric')
        raise TypeError(f'{kind} values, expected real numbers')
    return array.astype(float)


def _frozen(array):
    array.flags.writeable = False
    return array


@contextlib.contextmanager
def _quiet_stdout():
    """Silence PyBullet's C-level prints (URDF parser chatter) on file descriptor 1."""
    try:
        fd = os.dup(1)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, 'wb') as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        os.dup2(fd, 1)
        os.close(fd)


def default_urdf(config):
    """The shipped URDF the world loads: the merged variant unless ``sim.merge_fixed_links`` is off."""
    return share_file('urdf', 'hexapod_merged.urdf' if config.sim.merge_fixed_links else 'hexapod.urdf')


class World:
    """The hexapod in PyBullet; see the module docstring.

    ``measure_power=False`` skips the joint-power readout after every physics step (about 5 % of
    the step's time) for users that never read ``Observation.power``, such as the sim node.
    """

    def __init__(self, config, urdf_path=None, measure_power=True):
        self.config = config
        self._measure_power = measure_power
        sim = config.sim
        self._dt = config.physics_dt
        self._substeps = sim.substeps
        gui = config.gui
        if problem := display_problem(config):
            raise RuntimeError(problem)
        self._client = p.connect(p.GUI if gui else p.DIRECT)
        if self._client < 0:
            raise RuntimeError('cannot connect to the PyBullet physics server')
        try:
            self._build(config, urdf_path)
        except Exception:
            p.disconnect(self._client)
            self._client = -1
            raise

    # -- construction -------------------------------------------------------------------------
    def _build(self, config, urdf_path):
        cid = self._client
        sim = config.sim
        p.resetSimulation(physicsClientId=cid)
        p.setGravity(0, 0, -GRAVITY, physicsClientId=cid)
        p.setPhysicsEngineParameter(fixedTimeStep=self._dt, numSolverIterations=sim.solver_iterations,
                                    numSubSteps=0, deterministicOverlappingPairs=1, physicsClientId=cid)
        plane_shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
        plane_visual = p.createVisualShape(p.GEOM_BOX, halfExtents=[20, 20, 0.0005],
                                           visualFramePosition=[0, 0, -0.0005],
                                           rgbaColor=[0.85, 0.85, 0.8, 1], physicsClientId=cid)
        self.plane = p.createMultiBody(0, plane_shape, plane_visual, physicsClientId=cid)
        p.changeDynamics(self.plane, -1, lateralFriction=sim.ground_friction, physicsClientId=cid)
        path = str(urdf_path if urdf_path is not None else default_urdf(config))
        with _quiet_stdout():
            self.robot = p.loadURDF(path, [0, 0, 0.2], flags=p.URDF_USE_INERTIA_FROM_FILE,
                                    physicsClientId=cid)
        if self.robot < 0:
            raise RuntimeError(f'cannot load URDF {path}')
        robot = self.robot
        joints, links = {}, {}
        for i in range(p.getNumJoints(robot, physicsClientId=cid)):
            info = p.getJointInfo(robot, i, physicsClientId=cid)
            links[info[12].decode()] = i
            if info[2] != p.JOINT_FIXED:
                joints[info[1].decode()] = (i, info[8], info[9], info[10], info[11])
        if set(joints) != set(ALL_JOINTS):
            raise RuntimeError(f'{path}: joints {sorted(joints)} do not match {sorted(ALL_JOINTS)}')
        self._joint_index = [joints[name][0] for name in ALL_JOINTS]
        self.lower = np.array([joints[name][1] for name in ALL_JOINTS])
        self.upper = np.array([joints[name][2] for name in ALL_JOINTS])
        self.max_force = np.array([joints[name][3] for name in ALL_JOINTS])
        self.max_velocity = np.array([joints[name][4] for name in ALL_JOINTS])
        self._max_force_list = self.max_force.tolist()
        self._gain = config.position_gain          # servo_rate x physics step (see Config.position_gain)
        self._gains = [self._gain] * len(ALL_JOINTS)
        # the foot link, or the tibia the foot sphere was merged into
        self._foot_links = [links.get(f'{leg}_foot', links[f'{leg}_tibia']) for leg in LEGS]
        self._foot_slot = {link: k for k, link in enumerate(self._foot_links)}
        self._foot_sphere = {}          # foot sphere centre in the foot link's inertial frame, radius
        for leg, link in zip(LEGS, self._foot_links):
            spheres = [s for s in p.getCollisionShapeData(robot, link, physicsClientId=cid)
                       if s[2] == p.GEOM_SPHERE]
            if len(spheres) != 1:
                raise RuntimeError(f'{path}: link {link} of leg {leg} has {len(spheres)} foot spheres')
            self._foot_sphere[leg] = (list(spheres[0][5]), spheres[0][3][0])
        soft = {'contactStiffness': sim.foot_stiffness, 'contactDamping': sim.foot_damping} \
            if sim.foot_stiffness > 0 else {}
        for link in range(-1, p.getNumJoints(robot, physicsClientId=cid)):
            if link in self._foot_slot:
                p.changeDynamics(robot, link, lateralFriction=sim.foot_friction, physicsClientId=cid, **soft)
            else:
                p.changeDynamics(robot, link, lateralFriction=sim.body_friction, physicsClientId=cid)
        self.mass = float(sum(p.getDynamicsInfo(robot, i, physicsClientId=cid)[0]
                              for i in range(-1, p.getNumJoints(robot, physicsClientId=cid))))
        info = p.getDynamicsInfo(robot, -1, physicsClientId=cid)
        self._com_to_frame = p.invertTransform(info[3], info[4])   # base inertial -> link frame
        self._stance = stance_targets().ravel()
        self._leg_slice = {leg: slice(3 * k, 3 * k + 3) for k, leg in enumerate(LEGS)}
        self._lifted = {leg: lifted_posture() for leg in LEGS}
        self._closed = False
        self.reset()

    # -- public API ---------------------------------------------------------------------------
    @property
    def disabled(self):
        """The disabled legs."""
        return frozenset(self._damage)

    @property
    def client(self):
        """The PyBullet physics client id of this world."""
        return self._client

    def reset(self, seed=None):
        """Start a run: stance posture, seeded heading, settle, then t = 0 with all legs enabled."""
        self._check_open()
        cfg = self.config
        self._rng = np.random.default_rng(cfg.seed if seed is None else seed)
        cid, robot = self._client, self.robot
        jitter = math.radians(cfg.sim.heading_jitter_deg)
        yaw = float(self._rng.uniform(-jitter, jitter)) if jitter > 0 else 0.0
        orn = p.getQuaternionFromEuler([0, 0, yaw])
        p.resetBasePositionAndOrientation(robot, [0, 0, 0.2], orn, physicsClientId=cid)
        p.resetBaseVelocity(robot, [0, 0, 0], [0, 0, 0], physicsClientId=cid)
        targets = np.append(self._stance, 0.0)
        for index, angle in zip(self._joint_index, targets):
            p.resetJointState(robot, index, float(angle), 0.0, physicsClientId=cid)
        # lower the body until the lowest sole is just above the floor
        p.resetBasePositionAndOrientation(robot, [0, 0, 0.2 - self._lowest_sole() + START_CLEARANCE], orn,
                                          physicsClientId=cid)
        self._damage = {}                     # leg -> (mode, locked angles)
        self._limp = []                       # indices (ALL_JOINTS order) of limp joints
        self._rearm = True
        self._contacts = np.zeros(NUM_LEGS)
        self._power = 0.0 if self._measure_power else math.nan
        self._step = 0
        stance = self._stance.reshape(NUM_LEGS, 3)
        for _ in range(int(round(cfg.sim.settle_time / cfg.control_period))):
            self._advance(stance, noise=False)
        self._step = 0
        return self.observe()

    def step(self, targets):
        """Apply (6, 3) joint targets (LEGS order; TC, CTr, FTi in rad), run one control step."""
        self._check_open()
        self._advance(self._targets(targets), noise=True)
        self._step += 1
        return self._observation(self._states)

    def set_disabled(self, legs, mode=None):
        """Disable exactly ``legs`` from now on (empty restores all), in damage ``mode``."""
        self._check_open()
        if isinstance(legs, str):
            raise ValueError(f'legs must be an iterable of leg names, not the string {legs!r}')
        try:
            legs = list(legs)
        except TypeError:
            raise ValueError(f'legs must be an iterable of leg names, not {legs!r}') from None
        for leg in legs:
            check_leg(leg)
        mode = self.config.damage.mode if mode is None else mode
        if mode not in DAMAGE_MODES:
            raise ValueError(f'unknown damage mode {mode!r}; expected one of {", ".join(DAMAGE_MODES)}')
        positions = None
        damage = {}
        for leg in LEGS:
            if leg not in legs:
                continue
            if leg in self._damage and self._damage[leg][0] == mode:
                damage[leg] = self._damage[leg]
                continue
            if positions is None:
                positions = self._joint_positions()
            damage[leg] = (mode, positions[self._leg_slice[leg]].copy())
        self._damage = damage
        self._rearm = True

    def observe(self):
        """The current state without stepping (contacts and power of the last step)."""
        self._check_open()
        return self._observation(p.getJointStates(self.robot, self._joint_index, physicsClientId=self._client))

    def _observation(self, states):
        cid, robot = self._client, self.robot
        com, orn = p.getBasePositionAndOrientation(robot, physicsClientId=cid)
        (vx, vy, vz), (wx, wy, wz) = p.getBaseVelocity(robot, physicsClientId=cid)
        frame, orn = p.multiplyTransforms(com, orn, *self._com_to_frame, physicsClientId=cid)
        rx, ry, rz = frame[0] - com[0], frame[1] - com[1], frame[2] - com[2]
        lin = (vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, vz + wx * ry - wy * rx)  # v + w x r
        joints = np.array([(s[0], s[1], s[3]) for s in states]).T
        if self._limp:
            joints[2][self._limp] = 0.0      # zero motor force (PyBullet reports a stale torque)
        return Observation(
            t=self._step * self.config.control_period, step=self._step,
            joint_positions=_frozen(joints[0]), joint_velocities=_frozen(joints[1]),
            joint_efforts=_frozen(joints[2]),
            contacts=_frozen(self._contacts.copy()),
            position=_frozen(np.array(frame)),
            rpy=_frozen(quaternion_to_rpy(orn)),
            orientation=_frozen(np.array(orn)),
            linear_velocity=_frozen(np.array(lin)), angular_velocity=_frozen(np.array((wx, wy, wz))),
            power=float(self._power))

    def render(self, width=320, height=240):
        """An RGB image (height, width, 3) of the robot from a camera following the trunk."""
        self._check_open()
        if not (isinstance(width, int) and isinstance(height, int) and 0 < width <= 4096 and 0 < height <= 4096):
            raise ValueError(f'image size {width!r} x {height!r} must be integers in 1..4096')
        cid = self._client
        target = self.observe().position
        view = p.computeViewMatrixFromYawPitchRoll(target.tolist(), 0.9, 30, -25, 0, 2, physicsClientId=cid)
        proj = p.computeProjectionMatrixFOV(50, width / height, 0.05, 10, physicsClientId=cid)
        image = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER,
                                 physicsClientId=cid)[2]
        return np.asarray(image, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()

    def close(self):
        """Disconnect the physics client (idempotent)."""
        if not getattr(self, '_closed', True) and self._client >= 0:
            p.disconnect(self._client)
        self._closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    # -- internals ----------------------------------------------------------------------------
    def _check_open(self):
        if self._closed:
            raise RuntimeError('the world is closed')

    def _targets(self, targets):
        """Validate ``targets`` into a (6, 3) float array; raise ValueError naming the problem."""
        if isinstance(targets, dict):
            unknown = [k for k in targets if k not in LEGS]
            if unknown:
                raise ValueError(f'unknown leg(s) {", ".join(map(repr, unknown))} in targets; '
                                 f'expected {", ".join(LEGS)}')
            missing = [leg for leg in LEGS if leg not in targets]
            if missing:
                raise ValueError(f'targets lack leg(s) {", ".join(missing)}')
            rows = [targets[leg] for leg in LEGS]
            try:
                array = np.array([_real(r) for r in rows])
            except (TypeError, ValueError) as exc:
                raise ValueError(f'targets are not numeric: {exc}') from None
        else:
            try:
                array = _real(targets)
            except (TypeError, ValueError) as exc:
                raise ValueError(f'targets are not a numeric (6, 3) array: {exc}') from None
        if array.shape != (NUM_LEGS, 3):
            raise ValueError(f'targets have shape {array.shape}, expected (6, 3): legs {", ".join(LEGS)} '
                             'x joints TC, CTr, FTi')
        if not np.isfinite(array).all():
            bad = [LEGS[i] for i in range(NUM_LEGS) if not np.all(np.isfinite(array[i]))]
            raise ValueError(f'targets of leg(s) {", ".join(bad)} are not finite')
        return array

    def _joint_positions(self):
        states = p.getJointStates(self.robot, self._joint_index, physicsClientId=self._client)
        return np.array([s[0] for s in states])

    def _lowest_sole(self):
        lowest = math.inf
        for leg, link in zip(LEGS, self._foot_links):
            state = p.getLinkState(self.robot, link, computeForwardKinematics=True,
                                   physicsClientId=self._client)
            centre, radius = self._foot_sphere[leg]
            world = p.multiplyTransforms(state[0], state[1], centre, [0, 0, 0, 1])[0]  # inertial frame
            lowest = min(lowest, world[2] - radius)
        return lowest

    def _advance(self, targets, noise):
        """Command the motors and run one control step of physics, averaging contacts and power."""
        cid, robot, cfg = self._client, self.robot, self.config
        command = np.zeros(len(ALL_JOINTS))          # BJ (last) held at 0
        command[:-1] = targets.reshape(-1)
        if noise and cfg.sim.motor_noise_rad > 0:
            command[:-1] += self._rng.normal(0.0, cfg.sim.motor_noise_rad, 3 * NUM_LEGS)
        limp = []
        for leg, (mode, locked) in self._damage.items():
            cols = self._leg_slice[leg]
            if mode == 'lifted':
                command[cols] = self._lifted[leg]
            elif mode == 'locked':
                command[cols] = locked
            else:
                limp.extend(range(cols.start, cols.stop))
        np.clip(command, self.lower, self.upper, out=command)
        driven = [k for k in range(len(ALL_JOINTS)) if k not in limp] if limp else range(len(ALL_JOINTS))
        self._limp = limp
        index = self._joint_index
        if self._rearm:
            # maxVelocity is only accepted one joint at a time; it stays with the joint motor
            for k in driven:
                p.setJointMotorControl2(robot, index[k], p.POSITION_CONTROL, targetPosition=float(command[k]),
                                        force=float(self.max_force[k]), positionGain=self._gain,
                                        maxVelocity=float(self.max_velocity[k]),
                                        physicsClientId=cid)
            if limp:
                p.setJointMotorControlArray(robot, [index[k] for k in limp], p.VELOCITY_CONTROL,
                                            targetVelocities=[0.0] * len(limp), forces=[0.0] * len(limp),
                                            physicsClientId=cid)
            self._rearm = False
        elif limp:
            p.setJointMotorControlArray(robot, [index[k] for k in driven], p.POSITION_CONTROL,
                                        targetPositions=command[driven].tolist(),
                                        forces=self.max_force[driven].tolist(),
                                        positionGains=[self._gain] * len(driven), physicsClientId=cid)
        else:
            p.setJointMotorControlArray(robot, index, p.POSITION_CONTROL, targetPositions=command.tolist(),
                                        forces=self._max_force_list, positionGains=self._gains,
                                        physicsClientId=cid)
        contacts = [0.0] * NUM_LEGS
        power = 0.0
        slot = self._foot_slot
        plane = self.plane
        step, get_contacts, get_states = p.stepSimulation, p.getContactPoints, p.getJointStates
        measure_power = self._measure_power
        for _ in range(self._substeps):
            step(physicsClientId=cid)
            for c in get_contacts(robot, plane, physicsClientId=cid):
                k = slot.get(c[3])
                if k is not None:
                    contacts[k] += c[9]
            if not measure_power:
                continue
            states = get_states(robot, index, physicsClientId=cid)
            if limp:        # a motor with zero force keeps reporting its last torque: skip it
                for k in driven:
                    power += abs(states[k][1] * states[k][3])
            else:
                for _, velocity, _, torque in states:
                    power += abs(velocity * torque)
        self._states = states if measure_power else get_states(robot, index, physicsClientId=cid)
        contacts = np.array(contacts) / self._substeps
        if noise and cfg.sim.contact_noise_n > 0:
            touching = contacts > 0
            contacts = np.where(touching, contacts + self._rng.normal(0.0, cfg.sim.contact_noise_n, NUM_LEGS), 0.0)
            np.maximum(contacts, 0.0, out=contacts)
        self._contacts = contacts
        self._power = power / self._substeps if measure_power else math.nan
