"""``liepc-tune``: search h, Q, R and the adaptive-step parameters over scenarios.

The paper leaves "a further study" of h, Q and R open (section V, Fig. 24/25 vary one
at a time on one loiter). This tool automates it: it flies every candidate parameter
set over a set of *tuning* scenarios in the offline simulator, scores it with a cost
the user weights, searches for the best, and then checks the winner on *held-out*
scenarios it was not tuned on.

Cost. For each scenario the metrics are

* ``time``: per leg, the time to capture a loiter (from the leg start until the
  cross-track distance to the pattern stays under ``capture_threshold``, 20 m; the
  whole leg if it never does) or the time to fly a waypoint leg (until ``t_max`` if it
  never ends), plus ``missed_waypoint_penalty`` (60 s) per waypoint not reached or
  switched;
* ``cross_track``: RMS of the cross-track distance over the waypoint legs and over the
  loiter legs after capture, m (the distance to the leg line for the paper's waypoint
  reference, to the route for ``reference: route``);
* ``effort``: RMS of the bank command, rad;
* ``activity``: RMS of the bank-command rate, rad/s (chattering);

and the scenario cost is ``sum_k w_k (m_k + f_k) / (p_k + f_k) / sum_k w_k`` where
``p_k`` is the metric of the paper's parameters on that scenario and ``f_k`` a small
floor (1 s, 1 m, 0.01 rad, 0.01 rad/s) that keeps near-zero metrics from dominating.
The candidate's cost is the mean over the scenarios: the paper's parameters score
exactly 1, lower is better.

Search. A Latin hypercube over the searched parameters (log-scaled ranges), then a
coordinate pattern search from the best point (each parameter moved up and down by a
step that halves when no move improves), until the evaluation budget is spent.
Candidates are flown in parallel (``concurrent.futures.ProcessPoolExecutor``).

Modules: :mod:`.space` (parameters and candidates), :mod:`.scenario_sets`,
:mod:`.objective` (flight metrics and cost), :mod:`.evaluation` (parallel jobs),
:mod:`.search`, :mod:`.landscape`, :mod:`.params_file`, :mod:`.report` (outputs) and
:mod:`.cli`.

Outputs (``--out DIR``, default ``runs/tune-<date>-<time>``): ``guidance_tuned.yaml``
(a ROS 2 parameters file for ``guidance_node`` in the layout of ``config/guidance.yaml``
with the tuned values), ``landscape.png`` (cost over h and c, the coefficient of the heading weight
``Q_psi = c h^2``: the paper's Fig. 24/25 study on all tuning scenarios at once),
``tune_report.json`` and ``tune_report.md`` (tuned and held-out costs and metrics of
the paper's parameters, the project defaults and the tuned set).
"""

from liepc_guidance.tools.tuner.cli import main

__all__ = ["main"]
