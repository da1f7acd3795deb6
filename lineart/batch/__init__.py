"""Batch rendering: meshes x views x styles in one run, on local processes or a Dask cluster.

The pieces, in order:

* :func:`load_spec` reads a jobs file (TOML or JSON) into a plain dict; :func:`plan` turns such
  a dict (plus command-line overrides) into a :class:`BatchPlan`: a list of :class:`Job` (one
  mesh file, one :class:`View`, one set of :class:`~lineart.options.Options`, one output SVG path) and the turntable
  previews asked for.
* :func:`run` renders the jobs. Jobs are grouped by mesh, so a worker loads a mesh and builds
  its Embree scene once (one :class:`~lineart.api.Renderer`) for all the views it is given; a
  group is split only when there are fewer groups than workers. Local runs use a
  ``concurrent.futures.ProcessPoolExecutor``; ``dask="local"`` or ``dask="tcp://host:8786"``
  send the same tasks to a Dask ``distributed`` cluster (the ``lineart[dask]`` extra).
* Every job is isolated: an exception fails that job alone (with its one-line reason), a
  crashed worker process fails only the job it was rendering (it is retried alone first), and
  outputs are written atomically, so no partial file is ever left.
* Every SVG carries a job hash in its metadata (``settings.job_hash``): the SHA-256 of the input
  file's bytes, the camera asked for, the settings and the lineart version. ``resume=True``
  skips jobs whose output already holds the same hash. ``lineart render`` embeds the same hash,
  so a batch output and a single render of the same job are byte-identical.
* :class:`BatchReport` lists every job (done, failed with its reason, skipped), with the camera
  used, per-stage timings and line counts, and writes it as a JSON or CSV manifest.

The library never prints: :class:`ProgressBar` (tqdm, optional) is a callback the command line
passes in.
"""

from lineart.batch.jobs import TURNTABLE_ELEVATION_DEG, Job, View, job_hash, turntable_camera
from lineart.batch.plan import OUTPUT_FIELDS, PREVIEW_FIELDS, BatchPlan, Preview, load_spec, plan
from lineart.batch.preview import turntable_preview, write_previews
from lineart.batch.progress import ProgressBar
from lineart.batch.report import BatchReport, JobResult
from lineart.batch.run import MESH_STAGES, RESULT_MODES, default_workers, make_tasks, render_job, run, run_task
from lineart.recipe import file_digest

__all__ = [
    "View",
    "Job",
    "BatchPlan",
    "Preview",
    "JobResult",
    "BatchReport",
    "ProgressBar",
    "load_spec",
    "plan",
    "run",
    "run_task",
    "make_tasks",
    "render_job",
    "job_hash",
    "file_digest",
    "turntable_camera",
    "turntable_preview",
    "write_previews",
    "default_workers",
    "MESH_STAGES",
    "RESULT_MODES",
    "OUTPUT_FIELDS",
    "PREVIEW_FIELDS",
    "TURNTABLE_ELEVATION_DEG",
]
