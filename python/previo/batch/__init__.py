"""Many runs at once (docs/batch.md): datasets x config grid x repeats, each task one `previo run` and its
evaluation, on Ray or a local process pool; results table and report."""

from previo.batch.runner import plan, run_batch
from previo.batch.spec import Spec, load_spec, spec_from_args, spec_from_dict

__all__ = ["Spec", "load_spec", "plan", "run_batch", "spec_from_args", "spec_from_dict"]
