"""The scripted search policies, each a :class:`~baselines.contract.Batchable` whose batched
form is the one implementation (:mod:`baselines.contract`):

* :mod:`~baselines.policies.basic_motion` - the paper's basic motion strategy ([M11] §IV),
  its memory in arrays (:mod:`~baselines.policies.basic_motion_batch`), its compiled kernels
  (:mod:`~baselines.policies.motion_kernels`) and obstacle detours
  (:mod:`~baselines.policies.detours`);
* :mod:`~baselines.policies.nonprobabilistic` - the same on circles instead of the curves
  (§V-B);
* :mod:`~baselines.policies.reference` - the parallel sweep and the random walkers.

``baselines.make_policy(name)`` builds them by name (``baselines.POLICIES``).
"""
