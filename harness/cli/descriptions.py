"""Each subcommand's long text: its parser's ``description`` (``--help``) and its section of docs/CLI.md."""

from __future__ import annotations

DESCRIPTIONS: dict[str, str] = {
    "validate": """\
Checks scenario files (strict keys with "did you mean", known categories, sane ranges,
`include:` resolved without cycles, YAML syntax errors with line numbers) and occluder mesh
folders: every file is read (none decomposed); a folder with no usable file exits 2, unusable
files among good ones are listed and skipped by every command. A frozen set's directory
(`python -m harness validate benchmarks/novel`) is checked against its manifest: the world
version and every shard's SHA-256. `scene` and `interact` take a frozen set too (its scenario).

Occluders from your own folder: `occluders: {source: {directory: PATH}}` (relative to the
scenario file). Every `.obj .stl .ply .glb` and `.urdf` file below it is a shape, except meshes
a URDF names (collision or visual): those belong to their URDF. A shape's category is the first
folder below PATH that holds it (`custom` at the top) and its id (`category#N`) is its index
within that category in path order. A shape's convex pieces are the file's own: a URDF's
`<collision>` elements (its `<visual>` ones only for a link without collision), placed by their
origins and scaled by `scale`, each mesh split into its connected parts (as V-HACD writes them
and SAPIEN loads them). Convex pieces are used as they are; only non-convex ones go through
CoACD, in a child process with a time limit (`ENVAWARE_DECOMPOSE_TIMEOUT`, default 300 s).
Decompositions, and failures, are cached in `$ENVAWARE_CACHE/coacd` (default
`~/.cache/envaware/coacd`), never in your folder. A scene decomposes only the shapes it draws;
a shape that fails or runs past the limit is skipped (recorded in the scene's `discarded` list),
never a crash. Which part came from where is in the scene spec (`occluders[].parts`).

Targets from outside: `target: {folders: [PATH, ...], scale: S}` uses PartNet-Mobility-style
folders (`mobility.urdf`, optional `semantics.txt` and `meta.json`) instead of the procedural
cabinets and tables, one per scene in turn, scaled by `scale` (PartNet-Mobility comes in a
normalised size) and stood on the ground. Its movable joints (revolute, prismatic, continuous)
are the doors, drawers and lids to push and pull. `docs/PROTOCOL.md` says what was checked on a
real one.

```
python -m harness validate scenarios/*.yaml
```
""",
    "scenarios": """\
Lists the scenarios that ship with the package (the checkout's `scenarios/`, or the installed
wheel's copy of it): name, scenes, tasks and description. A shipped scenario's name (`novel`,
`smoke.yaml`) works wherever a scenario file is asked for, when no file of that name is in the
current folder, and in `include:` (a file beside the including one comes first), so your own
scenario can start from one:

```
python -m harness scenarios
envaware-bench run novel --workers 2
printf 'include: novel\nname: mine\nscenes: 4\n' > mine.yaml && envaware-bench validate mine.yaml
```
""",
    "methods": """\
Lists the registered methods: the title the tables use, the short name flags take, whether it
needs training, its data, and what the method is in the paper's words.
""",
    "assets": """\
The asset library: occluder categories x splits with shape counts (the paper's Table 1) and the
target categories; with `--folder` (a mesh folder, or a scenario that uses one) also that
folder's shapes per category, its unusable files and how many shapes are decomposed, pending or
failed. `assets prepare` decomposes a whole mesh folder ahead of time, on N Ray workers, with a
progress bar (rate, time left, failures): a killed `prepare` resumes where it stopped (the cache
is its state); shapes that fail or run past `--timeout` are listed and skipped by every scene
(`--retry-failed` tries them again).

`assets prepare` on targets (an MJCF file, a PartNet-Mobility folder, a folder of either, or a
scenario with `target.folders`) reports each file instead: its movable parts with their joints and
ranges, the handles found and by which rule (named in the file, declared in a `targets.yaml`
beside it, or by geometry), the movable surface, its size at the scenario's `target.scale`, and
the share of its movable surface the Panda reaches from the scenario's robot ranges, with a
`target.scale` or `robot.x_range` that brings it within reach when too little is (`--scenario`
picks the ranges; default the scenario given, else scenarios/test.yaml). `assets fetch
franka-kitchen` downloads the Franka Kitchen's MJCF furniture (hinged and sliding cabinet doors, a
microwave) from the gymnasium-robotics wheel on PyPI into data/external/franka_kitchen/, with a
scenario of test.yaml whose targets they are.
""",
    "scene": """\
Builds, settles and observes scene I; prints assets, occluders, robot positions and points per
label; `--save` writes `DIR/scene.json` (the spec that rebuilds the scene) and `DIR/cloud.npz`
(`xyz` (N,3) float32, `normal` (N,3) float32, `segment` (N,) int8 with codes
0 target_body, 1 target_movable, 2 target_handle, 3 occluder; also `link`, `occluder`,
`link_names`, `segment_names`).
""",
    "interact": """\
Runs K interactions at random target points of scene I with the Panda at the scene's robot
position (or Where2Act's flying gripper) and prints one line each: point, link, label, reason,
joint motion, seconds; `--json` prints one object per line (`point`, `normal`, `label`,
`reason`, `joint_delta`, `seconds`, `contact`, `timings`, ...). The recording plays the robot
and target links on the `sim_time` timeline, with the target point, normal and contacts.
""",
    "collect": """\
Collects anchors until the scenario's quotas (`collection:`; paper: push 900 + 900, pull 300 +
2500) or `--limit` anchors are met, each with its positive and negative pair. One parquet shard
per scene, written atomically; rerun the same command to resume. `--workers N` runs N local
Ray workers, `--address` a Ray cluster (`docs/SCALING.md`: what each node needs, where data and
results live, what happens when a node is lost); the dataset does not depend on either. A directory holding
another collection is refused; a corrupt shard is named and only skipped (and recollected) with
`--repair`.

Every record also carries its **free-space label** (`free_label`, `free_reason`): the same
attempt replayed with every occluder removed.
""",
    "reference-data": """\
Collects whatever is missing of the six reference datasets the reference checkpoints train on
(`train_push`, `train_pull` with the Panda at R on scenarios/train.yaml; the same with
Where2Act's flying gripper; `train_multi_push`, `train_multi_pull` on
scenarios/train_multi.yaml), in that order, at the paper's quotas (push 900 successes + 900
failures, pull 300 + 2 500 anchors, each with its positive and negative pair). Each dataset
resumes from its shards, so on a fresh clone it continues from what was committed; interrupted at
any moment, nothing written is lost and nothing is counted twice. A progress bar shows the quotas
filled, records, records/s and the time left; each dataset appends a line per unit to its
`collect.log`. After each dataset (and when stopped) the status table of
`data/reference/README.md` is rewritten from the shards: counts, wall hours spent (each shard
records its own), hours left, code versions. With `RAY_ADDRESS` (or `--address`) set it runs on
that cluster, keeping as many units in flight as the cluster has CPUs. `--status` only prints
the table (and rewrites it). `--redo-failures` collects again, under this code, each unit whose
records blame the harness (`start_missed`, ...): its shard is replaced only if every other record
comes out the same and no anchor changes label (else the unit is named and kept; exit 1).

```
make reference-data                  # python -m harness reference-data, both cores
python -m harness reference-data --status
RAY_ADDRESS=head:6379 python -m harness reference-data --only train_multi_pull
```
""",
    "stats": """\
Counts by label, reason, pair kind, task and occluder category, the dropped anchors, and the
dataset's occluder influence (simulated records whose free-space label differs).
""",
    "influence": """\
The benchmark's premise as a number: the harness run's labelled attempts (same scenes, points,
R and seeds; Panda at R, oracle planner) replayed with every occluder removed. Prints
`attempts`, `influence` (fraction whose label changes, also split into success->failure and
failure->success), `harness_failures` (attempts failing for a reason of the harness itself:
`start_invalid`, `start_missed`, `unstable_sim`; must be 0), `success` and free-space success,
`by_reason`, and influence by occluder count and category. `--positives` also re-simulates
each scene's attempts with the contrastive positive's extra "uninfluential" occluder and
reports the agreement. Per-scene results are cached under `--out` (default
`runs/influence/<scenario>`), so an interrupted call resumes. `harness run` reports the same
figures for its own labelled points in `results.json` (`influence`).
""",
    "train": """\
Trains a learned method (Adam 1e-3, weight decay 1e-5, lr x0.9 every 5000 iterations, minority
class oversampled, validation AP per epoch on a split of the training data), saving its state
at every epoch's end and every 10 minutes inside an epoch; an interrupted run resumes at the batch
it had reached and ends with the weights of a run never interrupted. Beside the last iterate
every checkpoint keeps an exponential moving average (EMA) of the weights and their uniform
average over the last epoch (SWA), each validated every epoch with its F-maximising threshold;
it records its torch thread count and CPU (the same seed on another thread count is another run).
Profiles: `reference` (1 000 iterations: the shipped checkpoints), `cpu` (480 iterations on
14 400 samples), `demo` (40 iterations, minutes), `paper` (the released schedule: 100 epochs over
the whole dataset; a GPU).
""",
    "train-set": """\
Trains a set of checkpoints, every method of `--methods` x task of `--tasks` x seed of `--seeds`,
as independent jobs: `--workers` at a time on this machine (one thread each, `--threads` to
change it) or spread over a Ray cluster (`--address`). Each job is an ordinary resumable
`harness train` into `--runs` and ends by exporting its checkpoint weights only in float16 with
its log: seed 0 into the `--export` folder as `<method>_<task>.pt`, seed K into `seedK/` under
it, or wherever a template such as `DIR/{method}_{task}_s{seed}.pt` says. An exported job is
skipped and a started one resumes, so the same command continues an interrupted set; an export
that holds another training is refused, never overwritten. Each method trains on its reference
dataset under `--data` (`train_{task}`, W2A on `train_{task}_gripper`, O2O-M on
`train_multi_{task}`).
""",
    "checkpoints": """\
What each checkpoint in a folder is and how it was made, one row per `<method>_<task>.pt`: its
profile (and, for one exported from a learning curve, the profile it trained under), epochs x
batches, iterations and samples seen (batches of 30), the training's wall time, the last
validation AP and its sample count, the datasets, the code version, the stored precision and the
file's sha256. checkpoints/README.md quotes its table for the shipped folder. `--export FILE
--weights last|ema|swa --out OUT` writes a weights-only float16 copy of a finished training
checkpoint; with `--weights` it holds those weights alone, which `harness run` then scores.
""",
    "noise": """\
Training noise: scores every weights of each training checkpoint (the last iterate, the EMA and the
SWA) on the labelled points of frozen sets, as `harness run` scores them but without SMA rollouts
or dense scores, and writes per-run AP and F (at 0.5, and the best over thresholds) with the
between-run mean, standard deviation and range per method, weights and thread count: `runs.csv`,
`spread.csv` and `noise.md` under `--out`. Resumable (scores are cached per scene and checkpoint
digest); `--workers` processes.
""",
    "reliance": """\
Field reliance of a run of a frozen set: for every learned method of the run, each labelled point
is scored as the run scores it and again with the head's environment input (Ours' occlusion-field
feature, Ours w/o OF's nearest-points feature, O2O's pooled robot-point feature) replaced by its
mean over the scene's labelled points. Writes `reliance.json` in the run (per method and task: the
mean absolute change of the logit and of the score, AP as scored and with the input made uniform,
on the class-balanced points of the scored scenes) and reports the run again, so that results.json
(`reliance`) and the page carry it. W2A reads nothing beyond the point's own feature, and W2A-R
only R besides, one placement per frozen scene: both are listed without numbers. `--scenes N`
measures the first N scenes of each task. Resumable: logits are cached per scene and checkpoint
digest under the run's `cache/`.
""",
    "curves": """\
Learning curves that choose the training budget: trains each method, task and seed once in
epochs of `--step` batches (the paper's batch of 30 samples) up to `--step` x 2^(`--doublings` - 1)
batches, and reads the validation AP (a split of the training data by scene, at least 300
samples) after each epoch. Writes `learning_curves.csv`, `.png` and `.json` (the mean AP at each
doubling, the gain of each doubling, and the budget: the first doubling after which the next adds
less than 1 AP point for every method, else the largest measured). Each run is a resumable
training under `runs/curves/` (its state is never committed; the table keeps the curves of runs
made elsewhere); a later call with more doublings extends the same runs. `--write-only` trains
nothing and rewrites the three files from the runs as they stand (a run still training gives its
finished epochs), so progress can be committed while a long curve runs. A finished seed-0 run
keeps its snapshots at the budgets the rule can choose (the checkpoint a training of that budget
ends with, bit for bit) under `OUT/snapshots/`, weights only in float16, to be committed with the
table. `--export DIR`, once the budget is decided and `methods.training.PROFILES` has a
`reference` entry equal to it, copies each seed-0 snapshot at that budget to
`DIR/<method>_<task>.pt` as profile `reference`.
""",
    "run": """\
The main job. Builds the scenario's scenes, labels the evaluation points once by simulation,
scores them with every method and runs each method's SMA proposals, all under the same seeds;
writes metrics with 95% bootstrap intervals over scenes, tables, plots, raw predictions and the
recording. A method without a usable checkpoint is reported missing (on the console, in
`results.json` and under the tables, with the reason); the others still run. Scenes that cannot
be built are counted and listed the same way ("22 of 24 scenes; 2 failed: ..."); a run where no
scene builds exits 2. SMA proposals are distinct points (the confident ones first, then the
best-scored others), and the SMA table says how many trials and points each value is over.

An interrupted run resumes from `OUT/cache/` (ignored by git: about 0.5 MB per scene and task)
and, where the cache is gone (a fresh checkout), from `OUT/archive/`: the same per-scene results
written as each scene finishes, gzip'd, less the dense heatmap scores and captured replays that
only the recording draws (those are kept, with the cloud, for the scenes the recording replays).
The archive is small enough to commit (3 KB per scene and task on the smoke scenario, a few KB
at 30 points), so a run of more scenes than one machine can finish in one go is continued
elsewhere, and `harness report OUT` on a
checkout without a simulator recomputes every table from it. A damaged archive entry is refused
before any work, with its name. A cached or archived scene is reused only if the scenario's
contents (all but the number of scenes, so a scenario grown to more scenes keeps the scenes it
had) and the code (a digest of the Python sources of `harness/` and `methods/` and of
`pyproject.toml`, less the modules that only present results: the command line, `bench`, the
tables, the leaderboard and the recording, which no scene's work imports; commits that change no
such code keep the cache, uncommitted edits of it drop it) are the ones that made it, and a cached
method only if its checkpoint has the same SHA-256: a
changed checkpoint recomputes that method alone.
`results.json` and the table headers quote each checkpoint's file and digest, and paths below the
repository are written relative to it. A run that comes to exactly the numbers `OUT/results.json`
already holds keeps that file's commit, command and time (and says so), so resuming a committed
run on a fresh clone leaves its files byte for byte as they were.
""",
    "freeze": """\
Labels a scenario once: every scene's settled spec and its labelled points (label, reason,
free-space label, robot, link, handle) for each task, one parquet shard per scene and task,
and a manifest with the scenario itself, its digest, the seed, the world and code version,
counts and each shard's SHA-256. Resumable (rerun the same command). A set grows: freezing a
scenario that differs only in more scenes (and its name) into the same directory keeps every
shard, adds the new scenes and records in the manifest (`grown_from`) what it grew from; any
other difference, fewer scenes or another world version exits 2. `harness run
benchmarks/NAME` then takes the scenario from the manifest, checks every shard's checksum and
the world version (a changed shard or another world version exits 2 naming the file), reuses
the labels and only scores and runs the SMA rollouts. `--free-space-scenes N` gives free-space
labels (each point simulated again without the occluders: the occluder influence, two thirds of a
scene's labelling time) only to the scenes below index N that this call labels; the labels with the
occluders, which the scores and tables use, are the same either way, and the manifest counts the
scenes that have free-space labels. A set grown from N scenes with `--free-space-scenes N` keeps
the influence of its first N.
""",
    "report": """\
Regenerates the tables and plots of a run directory from its saved raw data (its cache, else its
archive); nothing is simulated.
""",
    "claims": """\
Checks the paper's six claims (Ours best on novel push and pull; contrastive learning helps; the
occlusion field helps; one-occluder training beats O2O-M; robot-aware affordance beats RRT-CA in
SMA; W2A is worst), and O2O against O2O-M (the same network on one-occluder and on
multi-occluder data), on a test-split and a novel-split run directory. Each claim is a list of
paired comparisons "a scores higher than b in metric on task of split"; a comparison is
confirmed when its paired 95% bootstrap interval over scenes lies above 0, contradicted when it
lies below, undecided otherwise, and a claim is confirmed when all its comparisons are and
contradicted when any is. Writes the Markdown (default `results/reference/REPRODUCTION.md`: the
runs, the checkpoints, our F-score / AP / SMA beside the paper's Tables 1 and 2, every comparison
with the paper's difference beside ours) and `claims.json` beside it. A split not given is *not
run*.
""",
    "recheck": """\
Simulates some scenes of a run again from nothing (a fresh directory: no cache, archive or
cloud) with the run's scenario, methods, checkpoints and seeds, and compares each fresh result
with the run's own (cache, else archive): spec, labels, scores, every SMA rollout, and the dense
scores and replays where the run kept them; timings are not compared. Everything is compared
exactly except the methods' scores, which may move by 1e-5 (float32 kernels differ between CPU
generations). Prints each scene as `identical` (bit for bit), `identical within tolerance` (only
scores moved; the largest move is named) or `DIFFERS` with the fields that differ, and exits 1
if any differs. Without `--scenes`, `--sample` scenes (default 4) are drawn from the scenario's
seed. This is how a committed run is checked without rerunning it all. Clouds do not depend on
the host (they are quantised before sampling); physics still follows the CPU's floating point,
so a scene re-simulated on another kind of CPU can differ, and the report names both machines
(docs/PROTOCOL.md section 9).
""",
    "leaderboard": """\
Merges run directories of the same benchmark (scenario contents, seed and world version) into
one table per benchmark and task: F-score, AP and SMA with intervals, each row's paired
difference to the best other row (bootstrapped over scenes on the points and scenes both
share; `*` when the interval excludes 0), the training budget and data of each checkpoint and
the code version. A run of another seed or version of a scenario is refused with the reason.
Writes Markdown (default `results/LEADERBOARD.md`), CSV and LaTeX.
""",
    "bench": """\
Measures every stage (scene, interaction, collection with 1 and 2 workers, training and
scoring on the evaluation path from before the speed-up and today's, side by side, a smoke run)
and writes `results/BENCHMARKS.md`. `--only influence` measures the occluder influence of
train, test and novel, push and pull, and replaces that section only. `--only agreement [--n
300] [--out FILE] [--before FILE]` labels a fixed list of attempts (scenes of train.yaml with 1
and with 5 occluders, push and pull) into a label file; with `--before`, a label file written
before a change to the interaction, it compares labels, reasons and seconds per attempt, writes
that section, and exits 1 if any label changed. `--only assets --folder PATH` measures an outside
occluder folder: scene 0 over its first 60 shapes on first use and from the cache (against the
procedural scene), and `assets prepare` of those and of the whole folder. The committed figures
used the 1 000 URDFs of `pybullet_data/random_urdfs` from the pybullet 3.2.7 wheel
(`pip download pybullet==3.2.7 --no-deps`, then unzip that folder). `--only mjcf` fetches the
Franka Kitchen's MJCF furniture (`assets fetch franka-kitchen`) and measures occluder influence,
free-space success and harness failures, push and pull, on the first 12 scenes of its scenario
and of test.yaml's procedural cabinets.

`--only settle [--scenario S] [--scenes 100]` settles draft 0 of each scene with the released
code's rule (5 000 consecutive still steps) and with the current one, and counts the scenes whose
settled poses differ by more than 1 mm or 0.01 rad. `--only world --base COMMIT [--scenes N] [--n
M]` times N scenes (draft, build, settle) and M labelled attempts with that commit's code (from
`git archive`, its own scenarios) and with this checkout, in one call on the same machine, and
reports the volume agreement of the coarse occluder pieces with the fine ones per category.
""",
}
"""The reference text of each subcommand (Markdown), shown by ``--help`` and in docs/CLI.md."""
