"""Sliding-mode trajectory tracking (SM-TT) of a differential-drive wheelchair.

Closed-loop verification of planned trajectories, after Solea et al. §1.2–1.3, §3, §4:

* :mod:`smc.reference` — :class:`~smc.reference.Reference` (desired pose, velocities and
  their exact derivatives), :func:`~smc.reference.read_trajectory_csv` for any CSV with
  ``t,x,y,theta,v,omega``;
* :mod:`smc.controller` — :class:`~smc.controller.SMTTController` (eq. 11–13; the printed
  surface, the corrected mirror-symmetric one — default — and a reversible variant; the
  derivation is in the module docstring) and :class:`~smc.controller.KanayamaController`;
* :mod:`smc.plant` — PI-controlled 24 V DC drives with the chair's inertia, PWM
  saturation, anti-windup and encoders at Tc = 5 ms; :mod:`smc.odometry` — the
  :class:`~smc.odometry.Estimator` protocol and dead reckoning; :mod:`smc.msr` — the
  magnetic sensing ruler (missed and false markers) and marker placement;
  :mod:`smc.gyro` — a yaw-rate gyro's error model and simulation;
  :mod:`smc.ekf` — :class:`~smc.ekf.MarkerEKF`, odometry (and optionally the gyro) fused
  with ruler detections, with innovation gating and an integrity monitor
  (:mod:`smc.integrity`: ok / degraded / lost); :mod:`smc.faults` — injectable faults and
  the fault set; :mod:`smc.variation` — per-trial variation; :mod:`smc.navigation` —
  odometry/markers modes and the repeated trials of Tables 2 and 3;
* :mod:`smc.simulation` — :func:`~smc.simulation.simulate`, fixed-step, seeded, batched
  over B runs, with the :class:`~smc.simulation.CommandShaping` the drives receive (the
  reference at 5 ms plus the held correction, or the held 50 ms command);
  :mod:`smc.metrics` — Table-2 figures, settling time, the tracked a_w of every waypoint
  segment (:func:`~smc.metrics.segment_tracked_comfort`) and the true footprint's
  excursion;
* :mod:`smc.track` — :func:`~smc.track.track_trajectory` and
  :func:`~smc.track.track_batch` (what ``track`` and ``plan --track`` run; k, aw_max and
  a_max from the plan, :class:`~smc.reference.PlanInfo`), the verdict
  (:mod:`smc.verdict`: every check with its value and limit — with markers also
  "navigation not lost" and the :class:`~smc.verdict.NavigationStatus` —, exit 5 when
  one fails);
  :mod:`smc.plots` — Figs. 9, 11, 12 and the per-segment panel;
  :mod:`comfort_planner.cli.track` — ``track``;
* :mod:`smc.synthetic` — analytic wheelchair routes for tests and benchmarks.
"""
