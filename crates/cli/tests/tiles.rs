//! `skylit tiles` as a process: killed halfway (SIGKILL) and started again
//! it ends with the same bytes as a run that was never stopped, and it
//! leaves nothing of the killed run behind.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A scratch folder for one test, emptied first.
fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch folder");
    dir
}

fn tiles(out: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_skylit"));
    c.current_dir(repo())
        .args(["tiles", "examples/district.gml", "--tile-size", "64"])
        .args(["--texel-size", "0.5", "--rays", "64", "-q", "-o"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

#[test]
fn a_killed_run_started_again_gives_the_same_bytes() {
    let whole = scratch("tiles-whole");
    let out = tiles(&whole).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // the bake's default sampling, recorded with the tileset
    let tileset: serde_json::Value =
        serde_json::from_slice(&std::fs::read(whole.join("tileset.json")).unwrap()).unwrap();
    let recorded = &tileset["asset"]["extras"]["skylit"];
    assert_eq!(recorded["rays"], 64);
    assert_eq!(recorded["sampling"], "3 interleaved global sets");
    assert_eq!(recorded["direction_sets"], 3);

    // the same run, killed once a few tiles are done
    let killed = scratch("tiles-killed");
    let mut child = tiles(&killed).spawn().unwrap();
    let done = killed.join(".skylit/done");
    let start = Instant::now();
    loop {
        let n = std::fs::read_dir(&done).map(|d| d.count()).unwrap_or(0);
        if n >= 3 || start.elapsed() > Duration::from_secs(600) {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap(); // SIGKILL: no clean-up of any kind
    child.wait().unwrap();
    assert!(
        !killed.join("tileset.json").exists(),
        "the run finished before it could be killed"
    );

    // started again: it keeps the finished tiles and ends like the whole run
    let out = tiles(&killed).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    skylit_testkit::tree::assert_same_files(&whole, &killed, "the killed run started again");
}

#[test]
fn a_second_run_on_a_busy_folder_is_refused() {
    let dir = scratch("tiles-busy");
    std::fs::create_dir_all(dir.join(".skylit")).unwrap();
    // this test's own process holds the lock
    std::fs::write(dir.join(".skylit/lock"), std::process::id().to_string()).unwrap();
    let out = tiles(&dir).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("another skylit tiles run"), "{err}");
    assert!(!dir.join("tileset.json").exists());
}

/// The city the job tests cut: the example district in 64 m tiles, coarse
/// texels and few rays (seconds in a debug build).
const JOB_CITY: [&str; 7] = [
    "examples/district.gml",
    "--tile-size",
    "64",
    "--texel-size",
    "2",
    "--rays",
    "16",
];

/// `skylit` with `args`, run in the repository.
fn skylit(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_skylit"));
    c.current_dir(repo()).args(args);
    c
}

/// Runs `c`; its exit code, standard output and standard error.
fn output(c: &mut Command) -> (Option<i32>, String, String) {
    let out = c.output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The one-machine run of [`JOB_CITY`] into `dir`.
fn one_machine(dir: &Path) {
    let d = dir.to_str().unwrap();
    let (code, _, err) = output(skylit(&["tiles"]).args(JOB_CITY).args(["-q", "-o", d]));
    assert_eq!(code, Some(0), "{err}");
}

/// `skylit tiles plan` of [`JOB_CITY`] into `dir`: its job count.
fn plan(dir: &Path) -> usize {
    let d = dir.to_str().unwrap();
    let (code, out, err) = output(
        skylit(&["tiles", "plan"])
            .args(JOB_CITY)
            .args(["-q", "-o", d]),
    );
    assert_eq!(code, Some(0), "{err}");
    let n = out
        .trim()
        .strip_suffix(" jobs")
        .unwrap_or_else(|| panic!("{out:?}"));
    n.parse().unwrap()
}

fn run_job(dir: &Path, k: usize) -> (Option<i32>, String, String) {
    output(&mut skylit(&[
        "tiles",
        "run",
        dir.to_str().unwrap(),
        "--job",
        &k.to_string(),
        "-q",
    ]))
}

fn finish(dir: &Path) -> (Option<i32>, String, String) {
    output(&mut skylit(&["tiles", "finish", dir.to_str().unwrap()]))
}

#[test]
fn plan_every_job_and_finish_write_the_bytes_of_the_one_machine_run() {
    let whole = scratch("jobs-whole");
    one_machine(&whole);
    let dir = scratch("jobs-steps");
    let jobs = plan(&dir);
    assert!(jobs >= 8, "{jobs} jobs");

    // nothing run yet: finish names the jobs and writes nothing
    let (code, _, err) = finish(&dir);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&format!("{jobs} of {jobs} jobs not done")),
        "{err}"
    );
    assert!(
        err.contains("job 0: tile") && err.contains("not baked"),
        "{err}"
    );
    assert!(!dir.join("tileset.json").exists());

    // every job but the last; job 1 from Kubernetes' variable, job 2 from Slurm's
    for k in 0..jobs - 1 {
        let mut c = skylit(&["tiles", "run", dir.to_str().unwrap(), "-q"]);
        match k {
            1 => c.env("JOB_COMPLETION_INDEX", "1"),
            2 => c.env("SLURM_ARRAY_TASK_ID", "2"),
            _ => c.args(["--job", &k.to_string()]),
        };
        let (code, _, err) = output(&mut c);
        assert_eq!(code, Some(0), "job {k}: {err}");
        assert!(err.contains(&format!("job {k} of {jobs}")), "{err}");
    }
    let last = jobs - 1;
    let (code, _, err) = finish(&dir);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "1 of {jobs} jobs not done (the first: job {last})"
        )),
        "{err}"
    );
    let (code, _, err) = run_job(&dir, last);
    assert_eq!(code, Some(0), "{err}");

    // a job run again keeps its tiles and rewrites nothing
    let before = skylit_testkit::tree::files(&dir);
    let (code, _, err) = run_job(&dir, 0);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("0 baked, 1 kept"), "{err}");
    assert_eq!(before, skylit_testkit::tree::files(&dir), "job 0 run again");

    // a GLB truncated on disk: finish misses its job, the job redoes it
    let plan_doc: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("plan.json")).unwrap()).unwrap();
    let key = &plan_doc["tiles"][3]["key"];
    let glb = dir.join(format!(
        "content/{}/{}/{}.glb",
        key["level"], key["x"], key["y"]
    ));
    let bytes = std::fs::read(&glb).unwrap();
    std::fs::write(&glb, &bytes[..bytes.len() / 2]).unwrap();
    let (code, _, err) = finish(&dir);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("(the first: job 3)"), "{err}");
    let (code, _, err) = run_job(&dir, 3);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("1 baked, 0 kept"), "{err}");

    let (code, _, err) = finish(&dir);
    assert_eq!(code, Some(0), "{err}");
    skylit_testkit::tree::assert_same_files(&whole, &dir, "plan, every job and finish");

    // a job that is not in the plan, and a job number from nowhere
    let (code, _, err) = run_job(&dir, jobs);
    assert_eq!(code, Some(1));
    assert!(
        err.contains(&format!("job {jobs}: the plan has jobs 0 to {last}")),
        "{err}"
    );
    let (code, _, err) = output(
        skylit(&["tiles", "run", dir.to_str().unwrap()])
            .env_remove("SKYLIT_JOB")
            .env_remove("JOB_COMPLETION_INDEX")
            .env_remove("SLURM_ARRAY_TASK_ID"),
    );
    assert_eq!(code, Some(1));
    assert!(err.contains("which job?"), "{err}");
}

/// A process the test started, killed (SIGKILL, by its id) when dropped.
struct Started(std::process::Child);

impl Drop for Started {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The processes whose parent is `pid` (Linux `/proc/<pid>/stat`).
fn children_of(pid: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(child) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
            continue;
        };
        // pid (comm) state ppid …: comm may hold spaces, so after the last ')'
        let after = &stat[stat.rfind(')').map_or(0, |i| i + 1)..];
        if after.split_whitespace().nth(1) == Some(&pid.to_string()) {
            out.push(child);
        }
    }
    out
}

/// How many `skylit tiles run` processes `pid` has started and that still run.
fn tile_jobs_of(pid: u32) -> usize {
    children_of(pid)
        .into_iter()
        .filter(|child| {
            std::fs::read(format!("/proc/{child}/cmdline")).is_ok_and(|cmd| {
                let args: Vec<&[u8]> = cmd.split(|&b| b == 0).collect();
                args.windows(2).any(|w| w == [&b"tiles"[..], &b"run"[..]])
            })
        })
        .count()
}

/// Waits until `ready` holds, at most `secs` seconds.
fn wait_for(what: &str, secs: u64, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ready() {
        assert!(
            start.elapsed() < Duration::from_secs(secs),
            "waited {secs} s for {what}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A local Dask cluster: `dask scheduler` and workers on 127.0.0.1, each
/// a process of this test, stopped by its id.
struct Cluster {
    dask: PathBuf,
    scheduler_file: PathBuf,
    _scheduler: Started,
    workers: Vec<Started>,
}

impl Cluster {
    fn start(python: &Path, dir: &Path, workers: usize) -> Cluster {
        let dask = python.with_file_name("dask");
        let scheduler_file = dir.join("scheduler.json");
        let scheduler = Started(
            Command::new(&dask)
                .args(["scheduler", "--host", "127.0.0.1", "--port", "0"])
                .args(["--no-dashboard", "--scheduler-file"])
                .arg(&scheduler_file)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        );
        wait_for("the scheduler", 120, || scheduler_file.exists());
        let mut cluster = Cluster {
            dask,
            scheduler_file,
            _scheduler: scheduler,
            workers: Vec::new(),
        };
        for _ in 0..workers {
            cluster.add_worker();
        }
        cluster.wait_for_workers(python, workers);
        cluster
    }

    /// Waits until `n` workers are registered with the scheduler, so that
    /// every one of them gets jobs.
    fn wait_for_workers(&self, python: &Path, n: usize) {
        let out = Command::new(python)
            .args([
                "-c",
                "import sys; from distributed import Client; \
                 c = Client(scheduler_file=sys.argv[1]); \
                 c.wait_for_workers(int(sys.argv[2]), timeout=120); c.close()",
            ])
            .arg(&self.scheduler_file)
            .arg(n.to_string())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    /// One more worker: one thread, no nanny (the process started is the
    /// worker, so killing it kills the worker).
    fn add_worker(&mut self) {
        self.workers.push(Started(
            Command::new(&self.dask)
                .args([
                    "worker",
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--host",
                    "127.0.0.1",
                ])
                .args(["--no-dashboard", "--scheduler-file"])
                .arg(&self.scheduler_file)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        ));
    }

    fn address(&self) -> String {
        let f: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&self.scheduler_file).unwrap()).unwrap();
        f["address"].as_str().unwrap().to_string()
    }

    /// The driver on `dir`, its output piped.
    fn driver(&self, python: &Path, dir: &Path) -> Command {
        let mut c = Command::new(python);
        c.current_dir(repo())
            .arg("python/skylit_dask/skylit_dask.py")
            .arg(dir)
            .args(["--scheduler", &self.address(), "--retries", "1", "--skylit"])
            .arg(env!("CARGO_BIN_EXE_skylit"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        c
    }
}

/// Records `.skylit/done/` holds.
fn done_records(dir: &Path) -> usize {
    std::fs::read_dir(dir.join(".skylit/done")).map_or(0, |d| d.count())
}

#[test]
fn dask_cluster_bakes_every_job_through_killed_workers_drivers_and_bad_input() {
    let Some(python) = skylit_testkit::python(&["distributed"]) else {
        return;
    };
    let whole = scratch("dask-whole");
    one_machine(&whole);
    let mut cluster = Cluster::start(&python, &scratch("dask-cluster"), 2);

    // 1. a worker killed while it runs a job: the job runs again elsewhere
    let dir = scratch("dask-killed-worker");
    let jobs = plan(&dir);
    assert!(jobs >= 8, "{jobs} jobs");
    let driver = Started(cluster.driver(&python, &dir).spawn().unwrap());
    let victim = cluster.workers[0].0.id();
    wait_for("a job on the first worker", 300, || {
        !children_of(victim).is_empty()
    });
    cluster.workers[0].0.kill().unwrap(); // SIGKILL, mid-job
    let out = driver.wait_output();
    assert_eq!(out.0, Some(0), "{}\n{}", out.1, out.2);
    assert!(out.1.contains(&format!("done {jobs}/{jobs}")), "{}", out.1);
    skylit_testkit::tree::assert_same_files(&whole, &dir, "Dask, a worker killed mid-job");
    cluster.workers.remove(0);
    cluster.add_worker();
    cluster.wait_for_workers(&python, 2);

    // 2. the driver killed and started again: what was done is not redone
    let dir = scratch("dask-killed-driver");
    plan(&dir);
    let mut driver = Started(cluster.driver(&python, &dir).spawn().unwrap());
    wait_for("two jobs done", 300, || done_records(&dir) >= 2);
    driver.0.kill().unwrap();
    driver.0.wait().unwrap();
    let done_before = done_records(&dir);
    let out = Started(cluster.driver(&python, &dir).spawn().unwrap()).wait_output();
    assert_eq!(out.0, Some(0), "{}\n{}", out.1, out.2);
    // "N jobs, D done, submitting S"
    let first = out.1.lines().next().unwrap_or_default();
    let numbers: Vec<usize> = first
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    let [n, done_at_start, submitted] = numbers[..] else {
        panic!("{first}");
    };
    assert_eq!(n, jobs, "{first}");
    assert!(
        done_at_start >= done_before,
        "{first} with {done_before} done before"
    );
    assert_eq!(done_at_start + submitted, jobs, "{first}");
    assert_eq!(out.1.matches(": job ").count(), submitted, "{}", out.1);
    // a job the killed driver started may still run on a worker (Dask lets
    // a running task finish): compare once every job process has ended
    wait_for("the killed driver's jobs to end", 300, || {
        cluster.workers.iter().all(|w| tile_jobs_of(w.0.id()) == 0)
    });
    skylit_testkit::tree::assert_same_files(&whole, &dir, "Dask, the driver started again");

    // 3. a damaged object: its jobs fail, named with tile and objects; the others finish
    let dir = scratch("dask-bad-input");
    plan(&dir);
    let doc: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("plan.json")).unwrap()).unwrap();
    let tile = &doc["tiles"][2];
    let item = tile["content"][0].as_u64().unwrap() as usize;
    let span = &doc["items"][item]["span"];
    let store = dir.join(doc["store"].as_str().unwrap());
    let mut bytes = std::fs::read(&store).unwrap();
    let at = span["offset"].as_u64().unwrap() as usize + 1;
    bytes[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes()); // the id's length
    std::fs::write(&store, bytes).unwrap();
    let out = Started(cluster.driver(&python, &dir).spawn().unwrap()).wait_output();
    assert_eq!(out.0, Some(1), "{}\n{}", out.1, out.2);
    let key = &tile["key"];
    let name = format!("{}/{}/{}", key["level"], key["x"], key["y"]);
    let report = out
        .1
        .lines()
        .find(|l| l.contains(&format!("failed       tile {name} ")));
    let report = report.unwrap_or_else(|| panic!("no report of tile {name}:\n{}", out.1));
    assert!(report.contains("damaged"), "{report}");
    // "F jobs failed: 2 …": the damaged object's tile, and those with it in their halo
    let line = out
        .1
        .lines()
        .find(|l| l.contains(" jobs failed: "))
        .unwrap_or_else(|| panic!("{}", out.1));
    let (count, list) = line.split_once(" jobs failed: ").unwrap();
    let failed: Vec<usize> = list.split(' ').map(|k| k.parse().unwrap()).collect();
    assert_eq!(failed.len(), count.parse::<usize>().unwrap(), "{line}");
    assert!(failed.contains(&2) && failed.len() < jobs, "{line}");
    assert_eq!(
        out.1.matches("done ").count() + failed.len(),
        jobs,
        "{}",
        out.1
    );
    let (code, _, err) = finish(&dir);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains(&format!("job 2: tile {name} failed")), "{err}");
}

impl Started {
    /// Waits for the process; exit code, standard output and error.
    fn wait_output(mut self) -> (Option<i32>, String, String) {
        use std::io::Read;
        let stderr = self.0.stderr.take().map(|mut e| {
            std::thread::spawn(move || {
                let mut err = String::new();
                let _ = e.read_to_string(&mut err);
                err
            })
        });
        let mut out = String::new();
        if let Some(mut o) = self.0.stdout.take() {
            o.read_to_string(&mut out).unwrap();
        }
        let code = self.0.wait().unwrap().code();
        let err = stderr.map(|t| t.join().unwrap()).unwrap_or_default();
        (code, out, err)
    }
}

/// `template` with each `{{KEY}}` replaced; every upper-case placeholder
/// must be given (Argo's own `{{item}}` and `{{inputs.…}}` stay).
fn render(template: &str, values: &[(&str, String)]) -> String {
    let mut out = template.to_string();
    for (k, v) in values {
        out = out.replace(&format!("{{{{{k}}}}}"), v);
    }
    let left: Vec<&str> = out
        .match_indices("{{")
        .map(|(i, _)| &out[i..out[i..].find("}}").map_or(out.len(), |j| i + j + 2)])
        .filter(|p| p[2..].starts_with(|c: char| c.is_ascii_uppercase()))
        .collect();
    assert!(left.is_empty(), "placeholders left: {left:?}");
    out
}

/// A YAML file as JSON, read by PyYAML.
fn yaml(python: &Path, file: &Path) -> serde_json::Value {
    let out = Command::new(python)
        .args([
            "-c",
            "import json, sys, yaml; print(json.dumps(yaml.safe_load(open(sys.argv[1]))))",
        ])
        .arg(file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn kubernetes_slurm_and_argo_templates_render_validate_and_run_a_job() {
    let Some(python) = skylit_testkit::python(&["yaml", "kubernetes_validate"]) else {
        return;
    };
    let dir = scratch("templates");
    let jobs = plan(&dir);
    let d = dir.to_str().unwrap().to_string();
    let read = |rel: &str| std::fs::read_to_string(repo().join(rel)).unwrap();

    // Kubernetes: an Indexed Job of `jobs` completions, valid against the
    // Job schema of Kubernetes 1.37 (strict: no unknown fields)
    let k8s = render(
        &read("deploy/kubernetes/tiles-job.yaml"),
        &[
            ("NAME", "city".into()),
            ("IMAGE", "registry.example/skylit:1".into()),
            ("CLAIM", "city-data".into()),
            ("DIR", d.clone()),
            ("JOBS", jobs.to_string()),
            ("PARALLELISM", "4".into()),
        ],
    );
    let file = dir.join("job.yaml");
    std::fs::write(&file, &k8s).unwrap();
    let out = Command::new(python.with_file_name("kubernetes-validate"))
        .args(["--strict", "--kubernetes-version", "1.37.0"])
        .arg(&file)
        .output()
        .unwrap();
    let said =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && said.contains("passed"), "{said}");
    let job = yaml(&python, &file);
    assert_eq!(job["kind"], "Job");
    assert_eq!(job["spec"]["completionMode"], "Indexed");
    assert_eq!(job["spec"]["completions"], jobs);
    let pod = &job["spec"]["template"]["spec"];
    assert_eq!(
        pod["volumes"][0]["persistentVolumeClaim"]["claimName"],
        "city-data"
    );
    // the pod's command, run here as Kubernetes runs index 1
    let command: Vec<String> =
        serde_json::from_value(pod["containers"][0]["command"].clone()).unwrap();
    assert_eq!(command[0], "skylit");
    let (code, _, err) = output(
        Command::new(env!("CARGO_BIN_EXE_skylit"))
            .args(&command[1..])
            .env_remove("SKYLIT_JOB")
            .env("JOB_COMPLETION_INDEX", "1"),
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains(&format!("job 1 of {jobs}")), "{err}");

    // Slurm: an array over the jobs; bash reads it, and the script runs task 2
    let sbatch = render(
        &read("deploy/slurm/tiles.sbatch"),
        &[
            ("DIR", d.clone()),
            ("LAST", (jobs - 1).to_string()),
            ("PARALLEL", "8".into()),
            ("SKYLIT", env!("CARGO_BIN_EXE_skylit").into()),
        ],
    );
    assert!(
        sbatch.contains(&format!("\n#SBATCH --array=0-{}%8\n", jobs - 1)),
        "{sbatch}"
    );
    let file = dir.join("tiles.sbatch");
    std::fs::write(&file, &sbatch).unwrap();
    let (code, _, err) = output(Command::new("bash").arg("-n").arg(&file));
    assert_eq!(code, Some(0), "{err}");
    let (code, _, err) = output(
        Command::new("bash")
            .arg(&file)
            .env_remove("SKYLIT_JOB")
            .env_remove("JOB_COMPLETION_INDEX")
            .env("SLURM_ARRAY_TASK_ID", "2"),
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains(&format!("job 2 of {jobs}")), "{err}");

    // Argo: plan, a step per job, finish, over one volume
    let argo = render(
        &read("deploy/argo/tiles-workflow.yaml"),
        &[
            ("NAME", "city".into()),
            ("IMAGE", "registry.example/skylit:1".into()),
            ("CLAIM", "city-data".into()),
            ("DIR", d.clone()),
            ("INPUTS", "/data/city.gml".into()),
            ("JOBS", jobs.to_string()),
            ("PARALLELISM", "4".into()),
        ],
    );
    let file = dir.join("workflow.yaml");
    std::fs::write(&file, &argo).unwrap();
    let wf = yaml(&python, &file);
    assert_eq!(wf["kind"], "Workflow");
    let steps = &wf["spec"]["templates"][0]["steps"];
    assert_eq!(steps[1][0]["withSequence"]["count"], jobs.to_string());
    let job_template = &wf["spec"]["templates"][2];
    assert_eq!(job_template["name"], "job");
    let command: Vec<String> =
        serde_json::from_value(job_template["container"]["command"].clone()).unwrap();
    assert_eq!(command[1..5], ["tiles", "run", d.as_str(), "--job"]);
}
