# Copyright 2026 ship_los_mpc maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.
"""
Studies at scale: parameter sweeps, Monte Carlo and tuning on Dask.

==============  =============================================================================
module          what it holds
==============  =============================================================================
``items``       items addressed like ``simulate --set`` (``los_guidance.lookahead``,
                ``mpc_controller.q[0]``), their ranges from ``core/settings.py``, the seed items
``spec``        the study definition (command line or study file) and its validation
``points``      expansion into runs: grid product, seeded random samples, seeds, run keys
``runner``      one run on a worker (importable by every Dask worker of the venv)
``store``       the results: journal flushed per run, ``results.csv``, ``results.parquet``
``engine``      the Dask client (LocalCluster or an external scheduler) and the run loop
``progress``    progress on a terminal (rich) or one plain line per interval
``summary``     ``summary.md`` and the figures
``paramsfile``  writing a point as a ROS 2 parameter file (``best.yaml``, ``--verify``)
``sweep``       the ``sweep`` command
``tune``        the ``tune`` command (Optuna)
``verify``      rerunning rows through the node graph
==============  =============================================================================
"""
