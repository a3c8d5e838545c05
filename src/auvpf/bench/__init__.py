"""Benchmark suite: speed of the controller, the plant and Table I, and our MPC side by side
with the nonlinear MPC tools a user would otherwise pick (issue 3). ``auvpf bench`` runs it.

One topic per module:

* :mod:`~auvpf.bench.timing`: timing statistics, the controller and plant steps, the
  waypoint-count scaling, machine information and the git revision;
* :mod:`~auvpf.bench.memory`: ``/proc`` readers, the process-tree memory sampler and
  Table I timed in a fresh interpreter;
* :mod:`~auvpf.bench.problems`: the MPC problems of eqs. (10)-(11) read from a closed-loop
  log (a plane is its MPC class), our plan and the nonlinear cost of a plan;
* :mod:`~auvpf.bench.reference`: the CasADi plane models, the IPOPT nonlinear MPC and the
  do-mpc set-up (optional packages, ``pip install 'auvpf[bench]'``);
* :mod:`~auvpf.bench.compare`: ours against the references, per problem and in the loop;
* :mod:`~auvpf.bench.navigation`: the navigation filter's step and the control step with it;
* :mod:`~auvpf.bench.suite`: :func:`~auvpf.bench.suite.run_benchmarks`, the table, the JSON
  and the ``auvpf bench`` subcommand.

What is measured (on the machine it runs on), and the keys of ``bench/results.json``:

1. ``controller_step_us.<method>.{median,p99,max}``: wall time (``time.perf_counter_ns``) of
   one full :meth:`~auvpf.controllers.PathFollowingController.step` (stage-1 setpoints and
   both MPCs), for each method, over every step of the lawnmower mission at the current
   [0.0417, 0.0963] m/s. The states of a closed-loop :func:`~auvpf.simulation.simulate` log
   are replayed, in order, through a fresh controller (after a warm-up on a throw-away one);
   the replayed thrusts are checked against the logged ones (``replay_max_thrust_diff_N``).
2. ``plant_step_us.constant.{median,p99,max}``: one :func:`~auvpf.simulation.plant_step`
   over one control period (0.1 s) in the constant current, replayed over the same log;
   ``plant_step_us.grid`` the same in that current sampled on a grid (``grid_ratio`` = grid /
   constant) and ``plant_step_us.grid_tide`` in the sum of that grid and a tide
   (``grid_tide_ratio`` = grid + tide / grid), the three replayed in turn, three times.
3. ``table1_wall_s``, ``table1_peak_rss_mb``: ``run_table1(jobs=2)`` in a fresh interpreter
   (``python -c``), so that start-up, imports and numba compilation or cache loading are
   counted. The peak memory is ``getrusage(RUSAGE_CHILDREN).ru_maxrss`` of this process after
   the child ended: the peak resident set of the *largest single process* of the child's tree
   (the main process or one worker), not their sum. ``table1.peak_pss_total_mb`` is the
   sampled peak of the whole tree (proportional set size: the pages the forked workers share
   with their parent counted once); ``table1.rss_mb_by_process`` gives each process's peak.
4. ``waypoint_scaling``: wall time of ``simulate`` + ``summarize`` of one 400 m straight level
   line split into 2, 1,000 and 10,000 waypoints (proposed method, no current, default
   settings), per count under ``runs``, and ``wall_ratio`` = 10,000 / 2 waypoints.
5. ``side_by_side.{horizontal,vertical}``: the MPC problems of eq. 10 and eq. 11 at states
   sampled along the same lawnmower run (measured plane state and the setpoints the
   controller used, from the log), solved by (a) our MPC (``plan`` of
   :class:`~auvpf.mpc.HorizontalMPC`, :class:`~auvpf.mpc.VerticalMPC`), (b) CasADi + IPOPT as
   a full nonlinear MPC, the reference for accuracy, and (c) do-mpc set up with the same
   model, cost and bounds. Times per solve, the speed-ups (their median time / ours), the
   first-move difference of ours against the reference and the relative difference of the
   optimal cost (both plans' costs evaluated by the same nonlinear RK4 rollout). The states
   are evenly spaced in time, so most lie on straight legs near their setpoints;
   ``side_by_side.transients.{horizontal,vertical}`` repeats the comparison at the states
   farthest from their setpoints (the start, course transitions, saturated turns).
6. ``nmpc_loop_energy_rel_diff``, ``nmpc_loop_time_rel_diff``: one whole mission with the
   nonlinear reference MPC in the loop in place of ours (same stage 1), as fractions
   ``(ours - nmpc) / nmpc``; ``nmpc_loop.mission`` says which mission was run.

7. ``filter_step_us.{observe,kernel}``: one navigation-filter step with the typical sensor
   suite (:meth:`auvpf.navigation.FilterNavigation.observe`, and the compiled step alone),
   replayed over the same lawnmower log; ``control_step_with_filter_us``: the filter step and
   the proposed method's control step on its estimates, per step.

CasADi and do-mpc are optional; without them their entries are ``null`` with a note, and the
rest still runs. ``--quick`` skips Table I, the waypoint scaling and the NMPC loop.
"""
