"""The thesis control model and the laws that use it.

Interface: a controller is ``update(t, state, reference) -> ControlOutput`` with ``reset()``
(:class:`~autopilot.control.base.Controller`); ``state`` and ``reference`` are NED/FRD
(:mod:`autopilot.types`), the thesis frame is used only inside (:mod:`autopilot.frames`
converts). Units: s, m, rad, N.

* :mod:`~autopilot.control.model`: M(q), C q', G, R_f, N, forward dynamics (3.18)-(3.73);
* :mod:`~autopilot.control.base`: the tracking structure shared by the thesis laws, e = q - q_d,
  Q = e' + L1 e, u = N^-1 R_f^-1 (M (q_d'' - L1 e' - L2 Q) + C q' + G) + u2 (4.18);
* :mod:`~autopilot.control.nominal` (u2 = 0), :mod:`~autopilot.control.robust` (4.26)/(4.31),
  :mod:`~autopilot.control.adaptive` (4.44)-(4.56), :mod:`~autopilot.control.pid` (a cascaded
  PID baseline);
* :mod:`~autopilot.control.allocation`: virtual input -> thrusts and tilts within the
  actuator limits, degrading force before torque;
* :mod:`~autopilot.control.trim`: hover trim and feasibility at an attitude;
* :mod:`~autopilot.control.laws`: the registry: a mission's ``controller:`` block ->
  :class:`~autopilot.control.laws.ControllerConfig` -> ``make_controller``.

To add a law: a rejection term with ``u2``, ``adapt``, ``estimate`` and ``reset``
(:class:`~autopilot.control.base.RejectionTerm`) for the thesis structure, or a whole
controller with ``update``/``reset``; then a name in ``laws.LAWS`` and a branch in
``make_controller``. Nothing here does I/O.
"""
