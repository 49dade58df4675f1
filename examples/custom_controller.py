"""Your own controller in a few lines: object-space computed torque on the nominal model.

    u = M_c (ddx_od + K_d de + K_p e) + C_c dx_o + G_c        (eq. (25) inverted)
    tau = J_e^T [F_Id + (J_o^T)^+ u]                           (eq. (34), no force feedback)

The controller asks for the nominal closed-chain model (``needs_model``): the
scenario's system, which a ``[truth]`` table may make differ from the plant.
Run it with ``python examples/custom_controller.py`` or
``cooppin simulate --controller examples/custom_controller.py:ComputedTorque``.
"""

from cooppin import Controller, RunOptions, simulate


class ComputedTorque(Controller):
    """Cancels the nominal dynamics (25); the error then obeys de'' + kd de' + kp e = 0."""

    name = "ct"
    needs_model = True  # receives the nominal CooperativeSystem as self.model
    supports_batch = True  # the law broadcasts: model.terms and the helpers take a batch of states whole

    def __init__(self, kinematics, model, kp=400.0, kd=40.0):
        super().__init__(kinematics, model)
        self.kp, self.kd = kp, kd  # [1/s^2], [1/s]: critically damped at 20 rad/s

    def law(self, meas, ref, z):
        e, de = self.tracking_error(meas, ref)  # eq. (26)
        m = self.model.terms(meas.q, meas.pose, meas.velocity, check=False)  # M_c, C_c, G_c of (25)
        u = m.inverse_dynamics(ref.ddx + self.kd * de + self.kp * e, meas.velocity)  # M_c ddx + C_c dx + G_c
        return self.object_law(meas, ref, u)


if __name__ == "__main__":
    for truth in ({}, {"payload.mass": 2.0}):  # the plant as modelled, then a payload 10x heavier
        _, result, summary = simulate(RunOptions(case="2", controller=ComputedTorque, truth=truth))
        print(f"truth {truth or 'nominal'}: {summary['status']}, ISE {summary['metrics']['ISE']:.3g}")
