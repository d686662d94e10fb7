"""Each connection element's force law evaluated by Exudyn, through the symbolic user function
the truth model compiles (:func:`forward.laws.symbolic`), away from rest, against the same law
evaluated with numpy: the element that is tested is the element that is simulated."""
import numpy as np
import pytest

from forward import laws
from forward.detail import ModelDetail
from scenarios.wagon import WagonParameters

W = WagonParameters()
D = ModelDetail()
Q0 = W.static_wheel_load

# a state away from rest: a few mm, a few mrad, some velocity (each law's branches active)
U = np.array([0.002, -0.003, -0.004])
ROT = np.array([0.004, -0.002, 0.003])
V = np.array([0.05, -0.04, 0.03])
OMEGA = np.array([0.02, -0.03, 0.01])


def exudyn_forces(law, u, rot, v, w):
    """ForceLocal and TorqueLocal of a RigidBodySpringDamper (ground -> a body displaced by u,
    rotated by the Tait-Bryan angles rot, moving with v and w) whose forces are ``law`` as a
    symbolic user function, evaluated by Exudyn in the initial state."""
    import exudyn as exu
    from exudyn import itemInterface as ii
    from exudyn.advancedUtilities import CreateSymbolicUserFunction
    from exudyn.rigidBodyUtilities import RigidBodyInertia, RotXYZ2RotationMatrix

    es = exu.symbolic
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.CreateGround()
    body = mbs.CreateRigidBody(inertia=RigidBodyInertia(mass=1.0, inertiaTensor=np.eye(3)),
                               referencePosition=[0.0, 0.0, 0.0],
                               initialDisplacement=list(u),
                               initialRotationMatrix=RotXYZ2RotationMatrix(list(rot)),
                               initialVelocity=list(v), initialAngularVelocity=list(w),
                               nodeType=exu.NodeType.RotationRxyz)
    m0 = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
    m1 = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
    o = mbs.AddObject(ii.ObjectConnectorRigidBodySpringDamper(
        markerNumbers=[m0, m1], stiffness=np.zeros((6, 6)), damping=np.zeros((6, 6))))
    sym = laws.symbolic()

    def UF(mbs_, t, itemNumber, displacement, rotation, velocity, angularVelocity,
           stiffness, damping, rotJ0, rotJ1, offset):
        r = law(displacement, rotation, velocity, angularVelocity, sym)
        if isinstance(r, es.Vector):          # as forward.model does for vector expressions
            return r
        return [x if not isinstance(x, (int, float)) else es.Real(float(x)) for x in r]

    sf = CreateSymbolicUserFunction(mbs, UF, "springForceTorqueUserFunction", o)
    mbs.SetObjectParameter(o, "springForceTorqueUserFunction", sf)
    mbs.Assemble()
    f = mbs.GetObjectOutput(o, exu.OutputVariableType.ForceLocal)
    t = mbs.GetObjectOutput(o, exu.OutputVariableType.TorqueLocal)
    state = [np.asarray(mbs.GetObjectOutput(o, getattr(exu.OutputVariableType, k)))
             for k in ("DisplacementLocal", "Rotation", "VelocityLocal", "AngularVelocityLocal")]
    del sf
    return np.concatenate([f, t]), state


LAWS = {
    "spring_nest": lambda u, r, v, w, M: laws.spring_nest(
        u, r, v, w, static_compression=0.05, wagon=W, detail=D, M=M),
    "centre_bowl": lambda u, r, v, w, M: laws.centre_bowl(
        u, r, v, w, static_compression=2e-4, wagon=W, detail=D, M=M),
    "side_bearers": lambda u, r, v, w, M: laws.side_bearers(
        u, r, v, w, wagon=W, detail=D, M=M),
    "primary": lambda u, r, v, w, M: laws.primary(
        u, r, v, w, static_load=W.static_primary_load, wagon=W, detail=D, M=M),
    "wheel_rail": lambda u, r, v, w, M: laws.wheel_rail(
        u, r, v, 0.001, +1, speed=16.7, wagon=W, detail=D, q_ref=Q0, M=M),
}


@pytest.mark.parametrize("name", sorted(LAWS))
def test_the_simulated_law_is_the_tested_law(name):
    law = LAWS[name]
    r_exudyn, state = exudyn_forces(law, U, ROT, V, OMEGA)
    # the state as Exudyn's connector sees it (relative, in marker 0's frame) is the one set
    for got, given in zip(state, (U, ROT, V, OMEGA)):
        np.testing.assert_allclose(got, given, rtol=0.02, atol=1e-5)
    r_numpy = np.array(law(*state, laws.NUMPY), dtype=float)
    assert np.abs(r_numpy).max() > 1.0, "the state must load the element"
    np.testing.assert_allclose(r_exudyn, r_numpy, rtol=1e-9, atol=1e-6 * np.abs(r_numpy).max())
