"""The stage graph, declared once. The runner checks it (every input produced upstream, every name a stage
is called with a parameter of its function, every params section a stage) before the first stage runs.

No stage lists its code or libraries: the runner derives them from the modules' imports (``pipeline.graph.
code_closure``) over the project's packages below; the dataset schema is left out of code hashes because
the validated values it produces are hashed instead (an edit to it re-runs the stages whose values change)."""

from pipeline.graph import PipelineSpec, StageSpec

PIPELINE = PipelineSpec(
    app_id="lfd-pipeline",
    config_model="stages.schema:DatasetConfig",
    external=("files",),
    packages=("contract", "kernels", "stages"),
    scenarios="scenarios",
    stages=(
        StageSpec(
            name="ingest",
            version=1,
            func="stages.ingest:run",
            inputs=("files",),
            outputs={"demos": "stages.types:Demonstrations"},
            config=("source", "space", "channels", "robot"),
            record="stages.ingest.view:record",
            description="raw files -> normalised demonstrations",
        ),
        StageSpec(
            name="joint_angles",
            version=1,
            func="stages.joint_angles:run",
            inputs=("demos",),
            outputs={"motions": "stages.types:Demonstrations", "arm": "stages.types:ArmAngles"},
            config=("space", "robot"),
            record="stages.joint_angles.view:record",
            description="skeleton -> 7 human arm angles -> Baxter joints (other sources pass through)",
        ),
        StageSpec(
            name="dtw_align",
            version=1,
            func="stages.dtw_align:run",
            inputs=("motions",),
            outputs={"alignment": "stages.types:Alignment"},
            config=("robot",),
            record="stages.dtw_align.view:record",
            description="demos -> DTW alignment to a reference (first, medoid, DBA)",
        ),
        StageSpec(
            name="bic_select",
            version=2,
            func="stages.bic_select:run",
            inputs=("alignment",),
            outputs={"bic": "stages.types:BicSelection"},
            record="stages.bic_select.view:record",
            description="aligned demos -> BIC over K (naive, effective sample size), held-out likelihood, chosen K",
        ),
        StageSpec(
            name="gmm_gmr",
            version=1,
            func="stages.gmm_gmr:run",
            inputs=("alignment", "bic"),
            outputs={"gmm": "stages.types:GaussianMixtureModel", "synthesis": "stages.types:Trajectory"},
            config=("robot",),
            record="stages.gmm_gmr.view:record",
            description="aligned demos + K -> GMM (k-means + EM) and the GMR trajectory with covariance",
        ),
        StageSpec(
            name="dmp",
            version=1,
            func="stages.dmp:run",
            inputs=("synthesis", "alignment"),
            outputs={"dmp": "stages.types:DmpResult"},
            config=("scenarios", "space", "robot"),
            record="stages.dmp.view:record",
            description="GMR trajectory -> DMP, its reproduction and one rollout per scenario",
        ),
        StageSpec(
            name="playback",
            version=1,
            func="stages.playback:run",
            inputs=("dmp",),
            outputs={"playback": "stages.types:PlaybackResult"},
            config=("scenarios", "space", "robot", "plane", "bodies"),
            record="stages.playback.view:record",
            verdicts="playback",
            description="every scenario played on the robot in PyBullet: limits, contacts, clearance, "
                        "tracking -> a verdict",
        ),
    ),
)
