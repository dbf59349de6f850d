"""Dynamic rigid bodies, coupled both ways with the fluid; their dynamics, contacts, joints and motors by MuJoCo.

Coupling [AIA+12]: a dynamic body is sampled like any obstacle (its own volume group, volumes computed once
at rest). Each step the reaction of every force a fluid particle got from the body's samples is summed into a
force and a torque about the body's centre of mass, in fixed point (``akinci2012.add_body_load``): the boundary
viscosity's or XSPH's (``viscosityBoundary``, ``xsphBoundary``; added by those stages) and, after the pressure
solve, the pressure's (``akinci2012._kernel_body_loads``). MuJoCo [TET12] then advances the bodies over the
fluid step dt with those loads held constant, in n = ceil(dt / bodyTimeStepSize) equal sub-steps (gravity,
contacts, joints and actuators inside MuJoCo); the body's samples are placed at the new pose with its rigid velocity
v = u + w x (x - c), which the fluid's next step sees. The coupling is explicit: the fluid of step k sees
the bodies of step k, the bodies of step k + 1 the loads of step k (as in [AIA+12] and SPlisHSPlasH).

Body model, all from the scene (SI units):
* mass and inertia from the closed mesh and ``density`` [kg/m^3] (MuJoCo's exact mesh inertia);
* collision shape (``collisionShape``): MuJoCo collides convex shapes, so a concave mesh (its convex hull 2 %
  larger) collides as its convex parts (CoACD, geometry/convex.py: a torus in 7 parts) when coacd is
  installed, and as its hull otherwise (a torus then behaves as a disc in contacts; a warning says so); the
  parts only collide: mass and inertia stay the whole mesh's. The fluid always sees the true surface;
* walls (``isWall`` / ``mapInvert``: the fluid inside) collide as one thin prism per triangle, extruded
  WALL_THICKNESS_RADII r outward (into the solid), so a body inside a box container rests on its floor;
  static obstacles and animated bodies (MuJoCo mocap bodies, posed every sub-step) as dynamic bodies do;
* contacts act at a distance of CONTACT_GAP_RADII r (MuJoCo's margin): bodies come to rest one particle
  diameter from each other and from the walls, so the fluid between them is pressed out, not crushed between
  two sample layers (at no gap a box sinking onto the floor threw the trapped particles out at 32 m/s);
* contacts: Coulomb friction ``friction`` (MuJoCo takes the larger of the two bodies'), and a contact
  spring-damper per unit mass, k = omega^2 and b = 2 zeta omega with omega = pi / (CONTACT_SUBSTEPS x
  bodyTimeStepSize) (a contact lasts about CONTACT_SUBSTEPS sub-steps) and zeta from ``restitution`` e as
  for a damped oscillator, zeta = -ln e / sqrt(pi^2 + ln^2 e). Measured (two spheres, no gravity): rebound
  ratios within 3 % of e for e >= 0.5; below, contacts separate a little faster than e says (e = 0.2 gives
  0.26, e = 0 gives 0.06).

Joints (SPlisHSPlasH's scene blocks; ``bodyID1`` / ``bodyID2`` are RigidBodies ``id`` values, or indices when
the bodies have no ids; ``position`` and ``axis`` in world coordinates at t = 0): BallJoints, HingeJoints,
UniversalJoints (``axis1``, ``axis2``), SliderJoints, and the motors TargetVelocityMotorHingeJoints,
TargetAngleMotorHingeJoints, TargetVelocityMotorSliderJoints, TargetPositionMotorSliderJoints with ``target``
or ``targetSequence`` [t0, v0, t1, v1, ...] (linear between the points; ``repeatSequence`` repeats it with
period t_last - t0). A joint's value is body2's motion relative to body1 (the angle from the start, the
angular velocity about ``axis``), as in SPlisHSPlasH: with MotorScene's target -6 rad/s its paddle (bodyID1)
turns at +6 rad/s about the axis relative to the tank (bodyID2), in pysplishsplash 2.19 and here. Joints form
MuJoCo's kinematic tree: the dynamic body of a joint to a static body hangs from the world; of two dynamic
bodies, body1 hangs from body2. Joint loops and joints to animated bodies are refused. Motors are MuJoCo
actuators: velocity motors a velocity servo of gain kv = VELOCITY_GAIN M / bodyTimeStepSize (M the joint's
inertia; the servo is implicit in MuJoCo's implicitfast integrator, so it is stable at any gain, reaches the
target within a sub-step and holds it against a load torque L to within L / kv: at kv = M / bodyTimeStepSize a
paddle in water ran 1.2 % slow), angle and position motors a critically damped servo with omega = MOTOR_OMEGA
/ bodyTimeStepSize (its stiffness is explicit in MuJoCo, so omega stays below the sub-step's rate).

Checkpoints hold MuJoCo's full integration state (mj_getState), so a resumed run continues bit for bit.

[AIA+12] N. Akinci, M. Ihmsen, G. Akinci, B. Solenthaler, M. Teschner, "Versatile rigid-fluid coupling for
         incompressible SPH", ACM TOG 31(4), 2012.
[TET12]  E. Todorov, T. Erez, Y. Tassa, "MuJoCo: a physics engine for model-based control", IROS 2012.
"""
from __future__ import annotations

import math
import time

import numpy as np
import quadrants as qd

from .. import backend
from .akinci2012 import LOAD_SCALE, _kernel_body_loads
from .rigid import _kernel_move, mat3, quaternion, vec3

WALL_THICKNESS_RADII = 10.0     # walls' collision prisms: this many particle radii thick
CONTACT_SUBSTEPS = 10           # a contact lasts about this many body sub-steps
CONTACT_GAP_RADII = 2.0         # bodies come to rest this many particle radii apart (one fluid layer)
VELOCITY_GAIN = 1000.0          # velocity servos: kv = VELOCITY_GAIN M / bodyTimeStepSize
MOTOR_OMEGA = 0.1               # angle / position servos: natural frequency x bodyTimeStepSize

JOINT_KINDS = {                 # scene block -> (MuJoCo joint type, motor: None, "velocity" or "position")
    "BallJoints": ("ball", None),
    "HingeJoints": ("hinge", None),
    "UniversalJoints": ("universal", None),
    "SliderJoints": ("slide", None),
    "TargetVelocityMotorHingeJoints": ("hinge", "velocity"),
    "TargetAngleMotorHingeJoints": ("hinge", "position"),
    "TargetVelocityMotorSliderJoints": ("slide", "velocity"),
    "TargetPositionMotorSliderJoints": ("slide", "position"),
}


class BodyModelError(ValueError):
    """A body or joint setup that MuJoCo cannot be given (the message names the scene key)."""


def restitution_damping(e: float) -> float:
    """The damping ratio zeta of a linear spring-damper whose rebound speed ratio is e."""
    if e <= 0.0:
        return 1.0
    ln = -math.log(e)
    return ln / math.sqrt(math.pi ** 2 + ln * ln)


def target_at(joint, t: float) -> float:
    """A motor's target at time t: ``target``, or ``targetSequence`` interpolated (and repeated)."""
    seq = joint.targetSequence
    if not seq:
        return float(joint.target)
    ts, vs = np.asarray(seq[0::2], float), np.asarray(seq[1::2], float)
    if joint.repeatSequence and len(ts) > 1 and ts[-1] > ts[0]:
        t = ts[0] + (t - ts[0]) % (ts[-1] - ts[0])
    return float(np.interp(t, ts, vs))


def _fmt(a) -> str:
    return " ".join(repr(float(c)) for c in np.ravel(a))


def _mat_quat(R) -> str:
    return _fmt(quaternion(R))


def _prisms(v, f, thickness: float, outward: bool):
    """One convex prism per triangle: the triangle and its copy moved ``thickness`` along its normal
    (outward for a closed mesh's outer side), as (6 x 3) vertex arrays; degenerate triangles are skipped."""
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(n, axis=1)
    keep = area2 > 1e-12 * max(float(area2.max(initial=0.0)), 1e-30)
    n = n[keep] / area2[keep, None]
    tri = tri[keep]
    d = (1.0 if outward else -1.0) * thickness * n
    return [np.concatenate([t, t + dk[None]]) for t, dk in zip(tri, d)]


class DynamicBodies:
    """The dynamic RigidBodies of a scene: their MuJoCo model and data, sample ranges and loads."""

    def __init__(self, loaded, boundary, body_of, meshes, motions: dict, r: float, joints: list):
        """body_of: every boundary sample's RigidBodies index; meshes: every body's placed triangles;
        motions: RigidBodies index -> Motion of the animated bodies; joints: (block name, index in it, joint,
        RigidBodies index of bodyID1, of bodyID2)."""
        import mujoco
        self.mj = mujoco
        scene = loaded.scene
        self.source = loaded.source
        self.boundary = boundary
        self.motions = motions
        self.max_substep = float(scene.Configuration.bodyTimeStepSize)
        self.dynamic = [i for i, rb in enumerate(scene.RigidBodies) if rb.isDynamic]
        self.ranges = {}                        # first sample and count (build refuses a body without samples)
        for i in self.dynamic:
            idx = np.nonzero(body_of == i)[0]
            self.ranges[i] = (int(idx[0]), len(idx))
        self.joints = joints
        self._actuators: list[str] = []
        self.motors: list = []                  # (joint, "velocity" or "position", MuJoCo joint name)
        self.mocap_center: dict = {}            # animated body -> its mesh centre at t = 0 (the mocap origin)
        self.parts = self._collision_parts(loaded, meshes)
        xml = self._mjcf(scene, meshes, r)
        try:
            self.model = mujoco.MjModel.from_xml_string(xml)
        except ValueError as exc:
            raise BodyModelError(f"{loaded.source}: RigidBodies: MuJoCo cannot build the bodies ({exc})") from None
        self.data = mujoco.MjData(self.model)
        m, d = self.model, self.data
        self.bid = {i: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"body{i}") for i in self.dynamic}
        self.mocap = {i: int(m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"body{i}")])
                      for i in motions}
        mujoco.mj_forward(m, d)
        self._servo_gains()
        self.pose0 = {i: (d.xpos[self.bid[i]].copy(), d.xmat[self.bid[i]].reshape(3, 3).copy()) for i in self.dynamic}
        for i in self.dynamic:          # a free body's initial velocity: of its centre of mass, and its spin
            bid, rb = self.bid[i], scene.RigidBodies[i]
            jid = m.body_jntadr[bid]
            if jid >= 0 and m.jnt_type[jid] == mujoco.mjtJoint.mjJNT_FREE:
                q = m.jnt_dofadr[jid]
                w = np.asarray(rb.angularVelocity, float)
                d.qvel[q:q + 3] = np.asarray(rb.velocity, float) - np.cross(w, d.xipos[bid] - d.xpos[bid])
                d.qvel[q + 3:q + 6] = d.xmat[bid].reshape(3, 3).T @ w          # MuJoCo: in the body's frame
        mujoco.mj_forward(m, d)
        nd = len(self.dynamic)
        dyn = np.full(boundary.n, -1, np.int32)
        for k, i in enumerate(self.dynamic):
            s, c = self.ranges[i]
            dyn[s:s + c] = k
        self.dyn = backend.field(qd.i32, boundary.n, self)
        self.dyn.from_numpy(dyn)
        self.centers = backend.field(qd.f32, nd, self, dim=3)     # centres of mass, set by place()
        self.loads = backend.field(qd.i64, 6 * nd, self)          # the step's loads, fixed point (LOAD_SCALE)
        self.last_loads = np.zeros((nd, 6))                        # the last step's loads [N, N m] (stats, tests)
        self.ms = {"loads": 0.0, "mujoco": 0.0, "place": 0.0}    # the last step's timings (benchmarks)

    # -- the MuJoCo model ----------------------------------------------------------------------------
    def _collision_parts(self, loaded, meshes) -> dict:
        """RigidBodies index -> the world-space vertex arrays of its convex parts, for the non-wall bodies that
        collide as parts (collisionShape 'parts', or 'auto' on a concave mesh with coacd installed)."""
        from ..extras import MissingExtra
        from ..geometry.convex import convex_parts, is_concave
        out = {}
        for i, rb in enumerate(loaded.scene.RigidBodies):
            if rb.isWall or rb.mapInvert or rb.collisionShape == "hull":
                continue
            v, f = meshes[i]
            if rb.collisionShape == "auto" and not is_concave(v, f):
                continue
            try:
                out[i] = convex_parts(v, f)
            except MissingExtra as exc:
                if rb.collisionShape == "parts":
                    raise BodyModelError(f"{loaded.source}: RigidBodies.{i}.collisionShape: {exc}") from None
                loaded.warnings.append(f"RigidBodies.{i}: the mesh is concave and collides as its convex hull "
                                       "(collisionShape 'auto'); its convex parts need coacd: "
                                       "pip install 'rankine[bodies]'")
        return out

    def _shape(self, i: int, assets: list, to_frame, contact: str, extra: str = "") -> list[str]:
        """Body i's convex parts as geoms (their meshes appended to ``assets``), the vertices mapped from world
        coordinates into the MuJoCo body's frame by ``to_frame``."""
        geoms = []
        for k, part in enumerate(self.parts[i]):
            assets.append(f'<mesh name="part{i}_{k}" vertex="{_fmt(to_frame(part))}"/>')
            geoms.append(f'<geom type="mesh" mesh="part{i}_{k}" {extra}{contact}/>')
        return geoms

    def _mjcf(self, scene, meshes, r: float) -> str:
        bodies = scene.RigidBodies
        cfg = scene.Configuration
        k_ref = math.pi / (CONTACT_SUBSTEPS * self.max_substep)
        assets, world = [], []
        gap = CONTACT_GAP_RADII * r

        def contact(rb) -> str:
            z = restitution_damping(rb.restitution)
            return (f'friction="{rb.friction!r} 0.005 0.0001" solref="{-k_ref * k_ref!r} {-2 * z * k_ref!r}" '
                    f'margin="{0.5 * gap!r}"')     # MuJoCo adds the two geoms' margins

        for i, rb in enumerate(bodies):
            v, f = meshes[i]
            if rb.isDynamic:
                continue
            if i in self.motions:                 # animated: a mocap body, posed every sub-step
                c = v.mean(axis=0)
                if i in self.parts:
                    geoms = self._shape(i, assets, lambda x, c=c: x - c, contact(rb))
                else:
                    assets.append(f'<mesh name="mesh{i}" vertex="{_fmt(v - c)}"/>')
                    geoms = [f'<geom type="mesh" mesh="mesh{i}" {contact(rb)}/>']
                world.append(f'<body name="body{i}" mocap="true" pos="{_fmt(c)}">{"".join(geoms)}</body>')
                self.mocap_center[i] = c
            elif rb.isWall or rb.mapInvert:          # a static body of its own (no joint: welded to the world)
                geoms = []
                for k, p in enumerate(_prisms(v, f, WALL_THICKNESS_RADII * r, _outward(v, f))):
                    assets.append(f'<mesh name="wall{i}_{k}" vertex="{_fmt(p)}"/>')
                    geoms.append(f'<geom type="mesh" mesh="wall{i}_{k}" {contact(rb)}/>')
                world.append(f'<body name="static{i}">{"".join(geoms)}</body>')
            elif i in self.parts:
                world.append(f'<body name="static{i}">{"".join(self._shape(i, assets, lambda x: x, contact(rb)))}'
                             '</body>')
            else:
                assets.append(f'<mesh name="mesh{i}" vertex="{_fmt(v)}"/>')
                world.append(f'<body name="static{i}"><geom type="mesh" mesh="mesh{i}" {contact(rb)}/></body>')
        parent, joint_of = self._tree(bodies)
        # two bodies a joint connects do not collide (a paddle hinged to its tank, close to the floor)
        name = {i: f"body{i}" if (rb.isDynamic or i in self.motions) else f"static{i}" for i, rb in enumerate(bodies)}
        exclude = "".join(f'<exclude body1="{name[i1]}" body2="{name[i2]}"/>' for _, _, _, i1, i2 in self.joints)

        def body_xml(i: int, R_parent, p_parent) -> str:
            rb = bodies[i]
            v, f = meshes[i]
            R, p = _rotation(rb), np.asarray(rb.translation, float)
            local = (v - p) @ R                          # the mesh in the body's frame
            faces = " ".join(str(int(c)) for c in np.ravel(f))
            assets.append(f'<mesh name="mesh{i}" vertex="{_fmt(local)}" face="{faces}" inertia="exact"/>')
            pos = R_parent.T @ (p - p_parent)
            xml = [f'<body name="body{i}" pos="{_fmt(pos)}" quat="{_mat_quat(R_parent.T @ R)}">']
            if i in joint_of:
                xml += self._joint_xml(i, joint_of[i], R, p)
            else:
                xml.append(f'<freejoint name="free{i}"/>')
            if i in self.parts:            # the whole mesh gives mass and inertia, its parts collide
                xml.append(f'<geom type="mesh" mesh="mesh{i}" density="{rb.density!r}" contype="0" conaffinity="0"/>')
                xml += self._shape(i, assets, lambda x, R=R, p=p: (x - p) @ R, contact(rb), 'density="0" ')
            else:
                xml.append(f'<geom type="mesh" mesh="mesh{i}" density="{rb.density!r}" {contact(rb)}/>')
            xml += [body_xml(c, R, p) for c in self.dynamic if parent.get(c) == i]
            xml.append("</body>")
            return "\n".join(xml)

        for i in self.dynamic:
            if parent.get(i) is None:
                world.append(body_xml(i, np.eye(3), np.zeros(3)))
        act = "\n".join(self._actuators)
        g = _fmt(cfg.gravitation)
        return (f'<mujoco><compiler angle="radian"/><option timestep="{self.max_substep!r}" gravity="{g}" '
                f'integrator="implicitfast" cone="elliptic"/>\n<asset>{"".join(assets)}</asset>\n'
                f'<worldbody>\n{chr(10).join(world)}\n</worldbody>\n<contact>{exclude}</contact>\n'
                f'<actuator>{act}</actuator></mujoco>')

    def _tree(self, bodies):
        """The kinematic tree the joints make: child -> parent (a dynamic body or None for the world) and
        child -> its joint records [(block, k, joint, sign)]."""
        parent, joint_of = {}, {}
        for block, k, j, i1, i2 in self.joints:
            where = f"{self.source}: {block}.{k}"
            for i in (i1, i2):
                if i in self.motions:
                    raise BodyModelError(f"{where}: RigidBodies.{i} is animated; joints to animated bodies are not "
                                         "supported (make it static or dynamic)")
            d1, d2 = bodies[i1].isDynamic, bodies[i2].isDynamic
            if not (d1 or d2):
                raise BodyModelError(f"{where}: neither body ({i1}, {i2}) is dynamic, so the joint has nothing to move")
            # SPlisHSPlasH's convention: a joint's value is body2's motion relative to body1 (measured with
            # pysplishsplash 2.19: MotorScene's paddle, bodyID1, on the static tank, bodyID2, with target -6
            # turns at +6 rad/s about the axis); MuJoCo's hinge measures the child relative to its parent
            child, other, sign = (i1, i2, -1.0) if d1 and (not d2 or i1 not in parent) else (i2, i1, 1.0)
            up = other if bodies[other].isDynamic else None
            if child in parent and parent[child] != up:
                raise BodyModelError(f"{where}: RigidBodies.{child} is already jointed to another body; joint loops "
                                     "and bodies with two parents are not supported")
            walk = up
            while walk is not None:
                if walk == child:
                    raise BodyModelError(f"{where}: the joints form a loop, which is not supported")
                walk = parent.get(walk)
            parent[child] = up
            joint_of.setdefault(child, []).append((block, k, j, sign))
        return parent, joint_of

    def _joint_xml(self, i: int, records, R, p) -> list[str]:
        out = []
        for block, k, j, sign in records:
            kind, motor = JOINT_KINDS[block]
            pos = _fmt(R.T @ (np.asarray(j.position, float) - p))
            name = f"joint{len(self.motors)}_{i}_{k}"
            if kind == "ball":
                out.append(f'<joint name="{name}" type="ball" pos="{pos}"/>')
                continue
            axes = [j.axis1, j.axis2] if kind == "universal" else [j.axis]
            for a, axis in enumerate(axes):
                ax = sign * (R.T @ np.asarray(axis, float))
                ax = ax / np.linalg.norm(ax)
                typ = "hinge" if kind in ("hinge", "universal") else "slide"
                out.append(f'<joint name="{name}_{a}" type="{typ}" pos="{pos}" axis="{_fmt(ax)}"/>')
            if motor is not None:
                kind_xml = "velocity" if motor == "velocity" else "position"
                self._actuators.append(f'<{kind_xml} name="motor{len(self.motors)}" joint="{name}_0"/>')
                self.motors.append((j, motor, f"{name}_0"))
        return out

    def _servo_gains(self):
        """Servo gains from each motor joint's inertia (its diagonal entry of the mass matrix)."""
        mj, m, d = self.mj, self.model, self.data
        if not self.motors:
            return
        M = np.zeros((m.nv, m.nv))
        if hasattr(d, "qM"):
            mj.mj_fullM(m, M, d.qM)                     # MuJoCo 3
        else:
            mj.mj_fullM(m, d, M)                        # MuJoCo 4
        for a, (_, motor, jname) in enumerate(self.motors):
            dof = m.jnt_dofadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, jname)]
            inertia = M[dof, dof]
            if motor == "velocity":
                kp, kv = 0.0, VELOCITY_GAIN * inertia / self.max_substep
            else:
                w = MOTOR_OMEGA / self.max_substep
                kp, kv = inertia * w * w, 2.0 * inertia * w
            m.actuator_gainprm[a, 0] = kv if motor == "velocity" else kp
            m.actuator_biasprm[a, :3] = (0.0, -kp, -kv)
            m.actuator_ctrllimited[a] = 0
            m.actuator_forcelimited[a] = 0

    # -- stepping --------------------------------------------------------------------------------------
    def advance(self, sim):
        """Sum the fluid's loads on every dynamic body, advance MuJoCo by the step's dt, place the samples."""
        mj, m, d = self.mj, self.model, self.data
        nd = len(self.dynamic)
        t0 = time.perf_counter()
        f, nb, b = sim.fluid, sim.neighbors, self.boundary.set
        k1, w1, k2, w2 = sim.solver.applied_kappa(sim)
        _kernel_body_loads(f.n, f["x"], f["m"], nb.fb.nbr, nb.fb.span, nb.fb.fw, b["x"], b["volume"], sim.rho0,
                           k1, float(w1), k2, float(w2), self.dyn, self.centers, self.loads)
        self.last_loads = self.loads.to_numpy().reshape(nd, 6).astype(np.float64) / LOAD_SCALE
        self.loads.fill(0)                      # the next step's viscosity stages add to it first
        t1 = time.perf_counter()
        n = max(1, math.ceil(sim.dt / self.max_substep - 1e-9))
        h = sim.dt / n
        m.opt.timestep = h
        d.xfrc_applied[:] = 0.0
        for k, i in enumerate(self.dynamic):
            d.xfrc_applied[self.bid[i]] = self.last_loads[k]
        for s in range(n):
            t = sim.t + s * h
            for a, (j, _, _) in enumerate(self.motors):
                d.ctrl[a] = target_at(j, t + h)
            for i, mid in self.mocap.items():
                pose = self.motions[i].pose(t + h)
                d.mocap_pos[mid] = pose.apply(self.mocap_center[i])
                d.mocap_quat[mid] = quaternion(pose.R)
            mj.mj_step(m, d)
        # mj_step leaves the poses and velocities it derived from the state before its last sub-step: refresh them
        mj.mj_kinematics(m, d)
        mj.mj_comPos(m, d)
        mj.mj_comVel(m, d)
        t2 = time.perf_counter()
        self.place()
        sim.sync()
        self.ms = {"loads": (t1 - t0) * 1e3, "mujoco": (t2 - t1) * 1e3, "place": (time.perf_counter() - t2) * 1e3}

    def place(self):
        """Put every dynamic body's samples at its pose, with its rigid velocity, and note its centre of mass (the
        loads of the next step are summed about it)."""
        b = self.boundary.set
        self.centers.from_numpy(np.asarray([self.data.xipos[self.bid[i]] for i in self.dynamic], np.float32))
        for i in self.dynamic:
            s, c = self.ranges[i]
            R, t, center, u, w = self._motion(i)
            _kernel_move(s, c, b["x0"], mat3(R.tolist()), vec3(*t), vec3(*center), vec3(*u), vec3(*w), b["x"], b["v"])

    def _motion(self, i: int):
        """Body i's rigid map from its rest pose (x = R x0 + t), its centre of mass and its velocities there."""
        mj, m, d = self.mj, self.model, self.data
        bid = self.bid[i]
        p0, R0 = self.pose0[i]
        R = d.xmat[bid].reshape(3, 3) @ R0.T
        t = d.xpos[bid] - R @ p0
        vel = np.zeros(6)
        mj.mj_objectVelocity(m, d, mj.mjtObj.mjOBJ_BODY, bid, vel, 0)
        return R, t, d.xipos[bid].copy(), vel[3:].copy(), vel[:3].copy()

    # -- reading ---------------------------------------------------------------------------------------
    def state_of(self, i: int):
        """(reference point, orientation quaternion (w, x, y, z), its velocity, angular velocity) of body i."""
        d = self.data
        R, _, c, u, w = self._motion(i)
        x = d.xpos[self.bid[i]].copy()
        return x, quaternion(d.xmat[self.bid[i]].reshape(3, 3)), u + np.cross(w, x - c), w

    def mass(self, i: int) -> float:
        """Body i's mass [kg] (density x the closed mesh's volume)."""
        return float(self.model.body_mass[self.bid[i]])

    def center_of_mass(self, i: int) -> np.ndarray:
        """Body i's centre of mass [m], world coordinates."""
        return self.data.xipos[self.bid[i]].copy()

    def rigid_map(self, i: int):
        """(R, t): body i's points are now at R x0 + t, x0 where they were at t = 0."""
        R, t, _, _, _ = self._motion(i)
        return R, t

    # -- checkpoints -----------------------------------------------------------------------------------
    def state(self) -> dict:
        mj = self.mj
        spec = mj.mjtState.mjSTATE_INTEGRATION
        s = np.zeros(mj.mj_stateSize(self.model, spec))
        mj.mj_getState(self.model, self.data, s, spec)
        return {"mujoco": [float(c) for c in s]}

    def load_state(self, meta: dict) -> None:
        mj = self.mj
        spec = mj.mjtState.mjSTATE_INTEGRATION
        s = np.asarray(meta["mujoco"], float)
        if len(s) != mj.mj_stateSize(self.model, spec):
            raise ValueError("the checkpoint's rigid-body state does not fit this scene's bodies")
        mj.mj_setState(self.model, self.data, s, spec)
        mj.mj_forward(self.model, self.data)           # (the caller places the samples: KinematicBodies.move)


def _rotation(rb):
    from ..geometry.sampling import rotation_matrix
    return rotation_matrix(rb.rotationAxis, rb.rotationAngle)


def _outward(v, f) -> bool:
    """Whether the triangles' normals point out of the mesh (positive signed volume)."""
    tri = v[f]
    return float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum()) >= 0.0
