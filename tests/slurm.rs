//! The Slurm scripts (`scripts/slurm`) on a real single-node cluster.
//!
//! [`tiles_rendered_as_a_job_array_merge_bit_identically`] starts a private Slurm in a temporary
//! directory: its own munge key, `munged` on its own socket, and `slurmctld` and `slurmd` on
//! ports no other daemon listens on, so a system Slurm or munge on the machine is neither used
//! nor disturbed. It then submits through `scripts/slurm/submit` twice:
//!
//! 1. with a stand-in for the luch binary that records its arguments, one tile set to fail
//!    once: the array tasks must receive exactly `render SCENE --tile I/N -o TILES/tile_I.exr
//!    --log-format json FLAGS...` (flags with spaces and commas intact), the failed tile must
//!    hold the merge back, and `TILES/resubmit 2` must render it again and release the merge,
//!    which must name the tiles 0 to N-1 in order. This part needs no Vulkan device.
//! 2. with the real binary, a small frame in six tiles: the merged PNG must be byte-identical,
//!    and its decoded pixels equal, to a one-process `luch render` of the same scene and flags,
//!    and what each task and the merge printed must be JSON events from `start` to `done`.
//!    This part needs a Vulkan device (see `require_device!` in tests/cli_support).
//!
//! Without the Slurm and munge programs (`scripts/setup` installs them), or when the daemons do
//! not start, the test prints a note and passes, unless the environment variable `CI` is
//! `true`, where it fails. Every wait has a deadline; a failure message carries the daemons'
//! log tails and the jobs' output files. The daemons and any job left are stopped on every
//! exit path (see [`Cluster`]'s `Drop`), then the directory is removed.
//!
//! [`submit_rejects_bad_arguments`] checks the scripts' one-line errors and needs no Slurm.

mod cli_support;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Read, Write};
use std::net::TcpListener;
use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use cli_support::{in_ci, luch, require_device, TempDir};

/// How long the daemons may take to come up until the node is idle.
const START_TIMEOUT: Duration = Duration::from_secs(45);
/// How long one submission may take from `submit` to the merged image.
const JOB_TIMEOUT: Duration = Duration::from_secs(150);
/// How long one Slurm client command (sbatch, scontrol, ...) may take.
const CLIENT_TIMEOUT: Duration = Duration::from_secs(30);
/// How long a daemon may take to exit after SIGTERM before it is killed.
const STOP_TIMEOUT: Duration = Duration::from_secs(5);
const POLL: Duration = Duration::from_millis(250);

/// Tiles of the frame rendered by the real binary, and its flags (after the scene).
const TILES: u32 = 6;
const RENDER_FLAGS: [&str; 4] = ["--width", "96", "--height", "64"];

/// Job states after which a job does not run again by itself.
const FINISHED_STATES: [&str; 9] = [
    "COMPLETED",
    "FAILED",
    "CANCELLED",
    "TIMEOUT",
    "NODE_FAIL",
    "OUT_OF_MEMORY",
    "PREEMPTED",
    "BOOT_FAIL",
    "DEADLINE",
];

fn repository() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn submit_script() -> PathBuf {
    repository().join("scripts/slurm/submit")
}

/// Environment variables that would point the Slurm commands at another cluster or change
/// their defaults (set, for instance, when the tests themselves run inside a Slurm job).
fn is_slurm_variable(name: &str) -> bool {
    [
        "SLURM_",
        "SBATCH_",
        "SALLOC_",
        "SRUN_",
        "SQUEUE_",
        "SINFO_",
        "SCONTROL_",
    ]
    .iter()
    .any(|prefix| name.starts_with(prefix))
}

/// A command with no inherited Slurm settings and `SLURM_CONF` set to `conf` (when given).
fn clean_command(program: impl AsRef<std::ffi::OsStr>, conf: Option<&Path>) -> Command {
    let mut command = Command::new(program);
    for (name, _) in std::env::vars_os() {
        if is_slurm_variable(&name.to_string_lossy()) {
            command.env_remove(&name);
        }
    }
    if let Some(conf) = conf {
        command.env("SLURM_CONF", conf);
    }
    command.stdin(Stdio::null());
    command
}

/// Runs `command`, killing it after `timeout`; `Err` says why it did not finish.
fn output_within(mut command: Command, timeout: Duration) -> Result<Output, String> {
    let description = format!("{command:?}");
    let mut child = command
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot run {description}: {e}"))?;
    let started = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(_)) => break,
            Ok(None) if started.elapsed() > timeout => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!("{description} did not finish within {timeout:?}"));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(20)),
            Err(e) => return Err(format!("waiting for {description}: {e}")),
        }
    }
    child
        .wait_with_output()
        .map_err(|e| format!("collecting the output of {description}: {e}"))
}

fn describe(output: &Output) -> String {
    format!(
        "{}\n--- stdout ---\n{}--- stderr ---\n{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

/// The last `lines` lines of the file at `path`, or why it could not be read.
fn tail(path: &Path, lines: usize) -> String {
    match std::fs::read(path) {
        Ok(bytes) => {
            let text = String::from_utf8_lossy(&bytes);
            let all: Vec<&str> = text.lines().collect();
            all[all.len().saturating_sub(lines)..].join("\n")
        }
        Err(e) => format!("(cannot read: {e})"),
    }
}

/// Where the Slurm and munge programs are: the daemons live in sbin directories, which are not
/// on every user's PATH.
struct Programs {
    munged: PathBuf,
    slurmctld: PathBuf,
    slurmd: PathBuf,
    sbatch: PathBuf,
    squeue: PathBuf,
    scontrol: PathBuf,
    scancel: PathBuf,
}

impl Programs {
    /// The programs, or the names of those missing.
    fn find() -> Result<Programs, String> {
        let mut dirs: Vec<PathBuf> = std::env::var_os("PATH")
            .map(|path| std::env::split_paths(&path).collect())
            .unwrap_or_default();
        for sbin in ["/usr/local/sbin", "/usr/sbin", "/sbin"] {
            dirs.push(PathBuf::from(sbin));
        }
        let mut missing = Vec::new();
        let mut find = |name: &str| {
            let found = dirs.iter().map(|d| d.join(name)).find(|p| {
                p.metadata()
                    .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
            });
            found.unwrap_or_else(|| {
                missing.push(name.to_owned());
                PathBuf::new()
            })
        };
        let programs = Programs {
            munged: find("munged"),
            slurmctld: find("slurmctld"),
            slurmd: find("slurmd"),
            sbatch: find("sbatch"),
            squeue: find("squeue"),
            scontrol: find("scontrol"),
            scancel: find("scancel"),
        };
        if missing.is_empty() {
            Ok(programs)
        } else {
            Err(missing.join(", "))
        }
    }
}

/// Two free TCP ports in a row for slurmctld and slurmd, starting from one derived from the
/// process id so that concurrent test runs start apart; each candidate is checked by binding.
fn free_port_pair() -> Result<u16, String> {
    let start = 10_000 + (std::process::id() % 10_000) * 2;
    for offset in (0..400).step_by(2) {
        let port = (start + offset) as u16;
        let free = |p: u16| TcpListener::bind(("0.0.0.0", p)).is_ok();
        if free(port) && free(port + 1) {
            return Ok(port);
        }
    }
    Err(format!("no two free ports in a row from {start}"))
}

/// The configuration of the single-node cluster: node `localhost` at 127.0.0.1 with `cpus`
/// CPUs in partition `debug`, every file under `dir`, no accounting and no cgroups.
fn slurm_conf(dir: &Path, user: &str, port: u16, cpus: usize) -> String {
    let d = dir.display();
    format!(
        "\
ClusterName=luchtest
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort={port}
SlurmdPort={slurmd_port}
SlurmUser={user}
SlurmdUser={user}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={d}/munge.socket
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
MailProg=/bin/true
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MessageTimeout=10
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=2
MinJobAge=600
SlurmctldDebug=info
SlurmdDebug=info
NodeName=localhost NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
",
        slurmd_port = port + 1,
    )
}

/// The user the test runs as: Slurm's daemons run as this user and so do the jobs.
fn user_name() -> String {
    let output = Command::new("id").arg("-un").output();
    match output {
        Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).trim().to_owned(),
        _ => std::env::var("USER").unwrap_or_else(|_| "root".into()),
    }
}

/// A daemon started by [`Cluster`], its stdout and stderr in `log`.
struct Daemon {
    name: &'static str,
    child: Child,
    log: PathBuf,
}

/// The private single-node cluster: munged, slurmctld and slurmd as child processes. Dropping
/// it cancels the jobs submitted through it, then stops the daemons (SIGTERM, SIGKILL after
/// [`STOP_TIMEOUT`]), in the reverse order of their start.
struct Cluster {
    programs: Programs,
    dir: PathBuf,
    conf: PathBuf,
    daemons: Vec<Daemon>,
    jobs: Vec<String>,
}

impl Cluster {
    /// Starts the daemons in `dir` and waits until the node is idle. `Err` holds why, with the
    /// daemons' logs; the daemons started so far are stopped by the drop.
    fn start(programs: Programs, dir: &Path) -> Result<Cluster, String> {
        for sub in ["state", "spool", "munge"] {
            std::fs::create_dir_all(dir.join(sub)).map_err(|e| format!("create {sub}: {e}"))?;
        }
        let port = free_port_pair()?;
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let conf = dir.join("slurm.conf");
        std::fs::write(&conf, slurm_conf(dir, &user_name(), port, cpus))
            .map_err(|e| format!("write slurm.conf: {e}"))?;
        let mut cluster = Cluster {
            programs,
            dir: dir.to_owned(),
            conf,
            daemons: Vec::new(),
            jobs: Vec::new(),
        };

        // A key of this cluster's own, readable by its owner only (munged refuses others).
        let key = dir.join("munge/munge.key");
        let mut random = [0u8; 1024];
        File::open("/dev/urandom")
            .and_then(|mut f| f.read_exact(&mut random))
            .map_err(|e| format!("read /dev/urandom: {e}"))?;
        std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&key)
            .and_then(|mut f| f.write_all(&random))
            .map_err(|e| format!("write the munge key: {e}"))?;
        let socket = dir.join("munge.socket");
        let munge = dir.join("munge");
        let mut munged = Command::new(&cluster.programs.munged);
        munged
            .args(["--foreground", "--force"])
            .arg(format!("--socket={}", socket.display()))
            .arg(format!("--key-file={}", key.display()))
            .arg(format!("--pid-file={}", munge.join("munged.pid").display()))
            .arg(format!(
                "--seed-file={}",
                munge.join("munged.seed").display()
            ))
            .arg(format!(
                "--log-file={}",
                munge.join("munged.file.log").display()
            ));
        cluster.spawn("munged", munged)?;
        cluster.wait_until("munged to create its socket", START_TIMEOUT, |_| {
            Ok(socket.exists())
        })?;

        let mut slurmctld = clean_command(&cluster.programs.slurmctld, Some(&cluster.conf));
        slurmctld.arg("-D").arg("-f").arg(&cluster.conf);
        cluster.spawn("slurmctld", slurmctld)?;
        let mut slurmd = clean_command(&cluster.programs.slurmd, Some(&cluster.conf));
        slurmd
            .arg("-D")
            .arg("-f")
            .arg(&cluster.conf)
            .args(["-N", "localhost"]);
        cluster.spawn("slurmd", slurmd)?;

        cluster.wait_until("node localhost to be idle", START_TIMEOUT, |c| {
            let node = c.client(&c.programs.scontrol, ["show", "node", "-o", "localhost"]);
            Ok(node.is_ok_and(|o| {
                let text = String::from_utf8_lossy(&o.stdout).into_owned();
                text.split_whitespace()
                    .any(|field| field.starts_with("State=IDLE"))
            }))
        })?;
        Ok(cluster)
    }

    /// Starts `command` as the daemon `name`, its stdout and stderr into `name.log`.
    fn spawn(&mut self, name: &'static str, mut command: Command) -> Result<(), String> {
        let log = self.dir.join(format!("{name}.log"));
        let file = File::create(&log).map_err(|e| format!("create {}: {e}", log.display()))?;
        let file2 = file.try_clone().map_err(|e| format!("{e}"))?;
        let child = command
            .stdin(Stdio::null())
            .stdout(file)
            .stderr(file2)
            .spawn()
            .map_err(|e| format!("cannot start {name} ({command:?}): {e}"))?;
        self.daemons.push(Daemon { name, child, log });
        Ok(())
    }

    /// Polls `ready` until it holds, failing at `timeout` or as soon as a daemon has exited.
    fn wait_until(
        &mut self,
        what: &str,
        timeout: Duration,
        mut ready: impl FnMut(&Cluster) -> Result<bool, String>,
    ) -> Result<(), String> {
        let started = Instant::now();
        loop {
            let exited = self.daemons.iter_mut().find_map(|daemon| {
                let status = daemon.child.try_wait().ok().flatten()?;
                Some(format!("{} exited ({status})", daemon.name))
            });
            if let Some(exited) = exited {
                return Err(format!(
                    "{exited} while waiting for {what}\n{}",
                    self.logs(&[])
                ));
            }
            match ready(self) {
                Ok(true) => return Ok(()),
                Ok(false) => {}
                Err(e) => return Err(format!("{e}\n{}", self.logs(&[]))),
            }
            if started.elapsed() > timeout {
                return Err(format!(
                    "timed out after {timeout:?} waiting for {what}\n{}",
                    self.logs(&[])
                ));
            }
            std::thread::sleep(POLL);
        }
    }

    /// Runs a Slurm client command against this cluster.
    fn client<I, S>(&self, program: &Path, args: I) -> Result<Output, String>
    where
        I: IntoIterator<Item = S>,
        S: AsRef<std::ffi::OsStr>,
    {
        let mut command = clean_command(program, Some(&self.conf));
        command.args(args);
        output_within(command, CLIENT_TIMEOUT)
    }

    /// Runs `program ARGS` (scripts/slurm/submit or a resubmit script) against this cluster,
    /// records the `render_job=` and `merge_job=` ids it prints, and returns them.
    fn submit<S: AsRef<std::ffi::OsStr>>(
        &mut self,
        program: &Path,
        args: &[S],
        job_logs: &Path,
    ) -> (String, String) {
        let mut command = clean_command(program, Some(&self.conf));
        command.args(args).env("PATH", self.path_with_slurm());
        let output = output_within(command, CLIENT_TIMEOUT)
            .unwrap_or_else(|e| panic!("{e}\n{}", self.logs(&[job_logs])));
        let text = String::from_utf8_lossy(&output.stdout).into_owned();
        let id = |key: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(key))
                .map(str::to_owned)
        };
        match (output.status.success(), id("render_job="), id("merge_job=")) {
            (true, Some(render), Some(merge)) => {
                self.jobs.push(render.clone());
                self.jobs.push(merge.clone());
                (render, merge)
            }
            _ => panic!(
                "{} did not submit a render and a merge job: {}\n{}",
                program.display(),
                describe(&output),
                self.logs(&[job_logs])
            ),
        }
    }

    /// PATH with the directory of the sbatch found first, so that the scripts run the Slurm
    /// commands this test found.
    fn path_with_slurm(&self) -> std::ffi::OsString {
        let mut dirs: Vec<PathBuf> = self
            .programs
            .sbatch
            .parent()
            .into_iter()
            .map(Path::to_owned)
            .collect();
        if let Some(path) = std::env::var_os("PATH") {
            dirs.extend(std::env::split_paths(&path));
        }
        std::env::join_paths(dirs).expect("join PATH")
    }

    /// The records `scontrol show job -o ID` prints, one per job or array task, as fields.
    fn job_records(&self, id: &str) -> Result<Vec<BTreeMap<String, String>>, String> {
        let output = self.client(&self.programs.scontrol, ["show", "job", "-o", id])?;
        if !output.status.success() {
            return Err(format!("scontrol show job {id}: {}", describe(&output)));
        }
        Ok(String::from_utf8_lossy(&output.stdout)
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(|line| {
                line.split_whitespace()
                    .filter_map(|field| field.split_once('='))
                    .map(|(k, v)| (k.to_owned(), v.to_owned()))
                    .collect()
            })
            .collect())
    }

    /// The state and reason of the (single) job `id`.
    fn job_state(&self, id: &str) -> Result<(String, String), String> {
        let records = self.job_records(id)?;
        let record = records
            .first()
            .ok_or_else(|| format!("scontrol knows no job {id}"))?;
        let field = |k: &str| record.get(k).cloned().unwrap_or_default();
        Ok((field("JobState"), field("Reason")))
    }

    /// Whether squeue still lists tasks of job `id` (pending, running or completing).
    fn has_queued_tasks(&self, id: &str) -> Result<bool, String> {
        let output = self.client(&self.programs.squeue, ["-h", "-o", "%i", "-j", id])?;
        Ok(!String::from_utf8_lossy(&output.stdout).trim().is_empty())
    }

    /// Waits until the merge job `merge` has finished and squeue lists none of `render`'s tasks;
    /// panics unless it completed.
    fn wait_for_merge(&mut self, render: &str, merge: &str, job_logs: &Path) {
        let mut last = (String::new(), String::new());
        let waited = self.wait_until(&format!("merge job {merge}"), JOB_TIMEOUT, |c| {
            last = c.job_state(merge)?;
            if last.1 == "DependencyNeverSatisfied" {
                return Err(format!(
                    "merge job {merge} will never start: a render task failed"
                ));
            }
            Ok(FINISHED_STATES.contains(&last.0.as_str()) && !c.has_queued_tasks(render)?)
        });
        if let Err(e) = waited {
            panic!("{e}\n{}", self.logs(&[job_logs]));
        }
        assert_eq!(
            last.0,
            "COMPLETED",
            "merge job {merge} ended {} ({})\n{}",
            last.0,
            last.1,
            self.logs(&[job_logs])
        );
    }

    /// The tails of the daemons' logs and of every file in `job_dirs`.
    fn logs(&self, job_dirs: &[&Path]) -> String {
        let mut text = String::new();
        for daemon in &self.daemons {
            text += &format!(
                "--- {} ({}) ---\n{}\n",
                daemon.name,
                daemon.log.display(),
                tail(&daemon.log, 30)
            );
        }
        for dir in job_dirs {
            let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
                .map(|entries| entries.filter_map(|e| e.ok().map(|e| e.path())).collect())
                .unwrap_or_default();
            files.sort();
            for file in files {
                text += &format!("--- {} ---\n{}\n", file.display(), tail(&file, 20));
            }
        }
        text
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if !self.jobs.is_empty() {
            let _ = self.client(&self.programs.scancel, &self.jobs);
            let started = Instant::now();
            while started.elapsed() < STOP_TIMEOUT * 2 {
                let queued = self.client(&self.programs.squeue, ["-h", "-o", "%i"]);
                if !queued.is_ok_and(|o| o.status.success() && o.stdout.trim_ascii().is_empty()) {
                    std::thread::sleep(POLL);
                } else {
                    break;
                }
            }
        }
        for daemon in self.daemons.iter_mut().rev() {
            if let Ok(None) = daemon.child.try_wait() {
                let _ = Command::new("kill")
                    .args(["-TERM", &daemon.child.id().to_string()])
                    .stderr(Stdio::null())
                    .status();
                let started = Instant::now();
                while matches!(daemon.child.try_wait(), Ok(None))
                    && started.elapsed() < STOP_TIMEOUT
                {
                    std::thread::sleep(Duration::from_millis(50));
                }
                let _ = daemon.child.kill();
            }
            let _ = daemon.child.wait();
        }
    }
}

/// A stand-in for the luch binary: records its arguments, one per line, as the tile it is asked
/// to write (render), or as the start of the image it is asked to write, followed by the
/// tiles it is given (merge); a render fails once, without output, while the file
/// `fail_tile_I` next to it exists.
const STAND_IN: &str = r#"#!/usr/bin/env bash
set -euo pipefail
here=$(dirname "$0")
output=""
previous=""
for arg in "$@"; do
    if [ "$previous" = -o ]; then output=$arg; fi
    previous=$arg
done
case $1 in
    render)
        if [ -e "$here/fail_tile_$SLURM_ARRAY_TASK_ID" ]; then
            rm "$here/fail_tile_$SLURM_ARRAY_TASK_ID"
            echo "failing tile $SLURM_ARRAY_TASK_ID once" >&2
            exit 1
        fi
        printf '%s\n' "$@" >"$output"
        ;;
    merge)
        printf '%s\n' "$@" >"$output.partial"
        shift
        tiles=()
        while [ "$1" != -o ]; do tiles+=("$1"); shift; done
        cat "${tiles[@]}" >>"$output.partial"
        mv "$output.partial" "$output"
        ;;
esac
"#;

/// The arguments the stand-in records for tile `tile` of `tiles`.
fn expected_render_arguments(
    scene: &Path,
    tile: u32,
    tiles: u32,
    tiles_dir: &Path,
    flags: &[&str],
) -> String {
    let mut lines = vec![
        "render".to_owned(),
        scene.display().to_string(),
        "--tile".to_owned(),
        format!("{tile}/{tiles}"),
        "-o".to_owned(),
        tiles_dir
            .join(format!("tile_{tile}.exr"))
            .display()
            .to_string(),
        "--log-format".to_owned(),
        "json".to_owned(),
    ];
    lines.extend(flags.iter().map(|f| f.to_string()));
    lines.join("\n") + "\n"
}

/// Part 1: the scripts' arguments, a failing tile and its re-run, with the stand-in binary.
fn check_arguments_and_rerun(cluster: &mut Cluster, dir: &TempDir) {
    let stand_in = dir.write("stand-in-luch", STAND_IN);
    std::fs::set_permissions(&stand_in, std::fs::Permissions::from_mode(0o755))
        .expect("make the stand-in executable");
    dir.write("fail_tile_2", "");
    let scene = dir.write("scene.toml", "# read only by the stand-in\n");
    let output = dir.join("stand-in.png");
    let tiles_dir = dir.join("stand-in.tiles");
    let logs = tiles_dir.join("logs");
    let tiles = 4;
    let flags = ["--width", "96", "--label", "two words, one comma"];

    let mut args: Vec<String> = vec![
        scene.display().to_string(),
        tiles.to_string(),
        output.display().to_string(),
        "--luch".into(),
        stand_in.display().to_string(),
        "--partition".into(),
        "debug".into(),
        "--".into(),
    ];
    args.extend(flags.iter().map(|f| f.to_string()));
    let (render, merge) = cluster.submit(&submit_script(), &args, &logs);

    let failed = cluster.wait_until("tile 2 to fail", JOB_TIMEOUT, |c| {
        Ok(c.job_state(&merge)?.1 == "DependencyNeverSatisfied" && !c.has_queued_tasks(&render)?)
    });
    if let Err(e) = failed {
        panic!("{e}\n{}", cluster.logs(&[&logs]));
    }
    let states: BTreeMap<String, String> = cluster
        .job_records(&render)
        .unwrap_or_else(|e| panic!("{e}"))
        .into_iter()
        .map(|r| {
            let field = |k: &str| r.get(k).cloned().unwrap_or_default();
            (field("ArrayTaskId"), field("JobState"))
        })
        .collect();
    let expected: BTreeMap<String, String> = (0..tiles)
        .map(|t| {
            (
                t.to_string(),
                if t == 2 { "FAILED" } else { "COMPLETED" }.to_owned(),
            )
        })
        .collect();
    assert_eq!(states, expected, "render array task states");
    assert!(!output.exists(), "the merge ran although tile 2 failed");

    let (rerender, remerge) = cluster.submit(&tiles_dir.join("resubmit"), &["2"], &logs);
    assert_ne!(rerender, render, "resubmit must submit a new render job");
    assert_eq!(remerge, merge, "resubmit must reuse the pending merge job");
    cluster.wait_for_merge(&rerender, &merge, &logs);

    for tile in 0..tiles {
        let path = tiles_dir.join(format!("tile_{tile}.exr"));
        let recorded = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("read {}: {e}\n{}", path.display(), cluster.logs(&[&logs])));
        assert_eq!(
            recorded,
            expected_render_arguments(&scene, tile, tiles, &tiles_dir, &flags),
            "arguments of the render of tile {tile}"
        );
    }
    let merged = std::fs::read_to_string(&output).expect("read the stand-in's merge");
    let mut expected = "merge\n".to_owned();
    for tile in 0..tiles {
        expected += &format!("{}\n", tiles_dir.join(format!("tile_{tile}.exr")).display());
    }
    expected += &format!("-o\n{}\n--log-format\njson\n", output.display());
    for tile in 0..tiles {
        expected += &expected_render_arguments(&scene, tile, tiles, &tiles_dir, &flags);
    }
    assert_eq!(
        merged,
        expected,
        "the merge must be given tiles 0 to {} in order, then the output",
        tiles - 1
    );
}

/// Part 2: a real frame in [`TILES`] tiles against a one-process render.
fn check_merged_frame(cluster: &mut Cluster, dir: &TempDir) {
    require_device!();
    let scene = repository().join("scenes/whitted.toml");
    let output = dir.join("farm.png");
    let tiles_dir = dir.join("farm.tiles");
    let logs = tiles_dir.join("logs");

    let mut args: Vec<String> = vec![
        scene.display().to_string(),
        TILES.to_string(),
        output.display().to_string(),
        "--luch".into(),
        env!("CARGO_BIN_EXE_luch").into(),
        "--".into(),
    ];
    args.extend(RENDER_FLAGS.iter().map(|f| f.to_string()));
    let (render, merge) = cluster.submit(&submit_script(), &args, &logs);
    cluster.wait_for_merge(&render, &merge, &logs);

    let single = dir.join("single.png");
    let mut single_args: Vec<String> = vec![
        "render".into(),
        scene.display().to_string(),
        "-o".into(),
        single.display().to_string(),
    ];
    single_args.extend(RENDER_FLAGS.iter().map(|f| f.to_string()));
    luch(&single_args).assert_ok();

    let merged_bytes = std::fs::read(&output).expect("read the merged image");
    let single_bytes = std::fs::read(&single).expect("read the one-process image");
    let merged_image = image::load_from_memory(&merged_bytes).expect("decode the merged PNG");
    let single_image = image::load_from_memory(&single_bytes).expect("decode the one-process PNG");
    assert_eq!(
        (merged_image.width(), merged_image.height()),
        (96, 64),
        "merged image size"
    );
    assert!(
        merged_image.as_bytes() == single_image.as_bytes()
            && merged_image.color() == single_image.color(),
        "the merged pixels differ from the one-process render"
    );
    assert!(
        merged_bytes == single_bytes,
        "the merged PNG file differs from the one-process render's"
    );

    let mut job_outputs: Vec<PathBuf> = (0..TILES)
        .map(|tile| logs.join(format!("render_{render}_{tile}.out")))
        .collect();
    job_outputs.push(logs.join(format!("merge_{merge}.out")));
    for out in job_outputs {
        let text =
            std::fs::read_to_string(&out).unwrap_or_else(|e| panic!("read {}: {e}", out.display()));
        let events: Vec<String> = text
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(|line| {
                let value: serde_json::Value = serde_json::from_str(line).unwrap_or_else(|e| {
                    panic!(
                        "{} holds a line that is not JSON ({e}): {line}",
                        out.display()
                    )
                });
                value["event"].as_str().unwrap_or_default().to_owned()
            })
            .collect();
        assert!(
            events.first().is_some_and(|e| e == "start")
                && events.last().is_some_and(|e| e == "done"),
            "{} must hold JSON events from start to done, got {events:?}",
            out.display()
        );
    }
}

/// Skips (with a note) or, under `CI=true`, fails with `why`.
fn unavailable(why: &str) {
    if in_ci() {
        panic!("CI=true but {why}");
    }
    eprintln!("note: skipping the Slurm test: {why}");
}

#[test]
fn tiles_rendered_as_a_job_array_merge_bit_identically() {
    let programs = match Programs::find() {
        Ok(programs) => programs,
        Err(missing) => {
            return unavailable(&format!(
                "Slurm or munge programs are missing: {missing} (scripts/setup installs them)"
            ))
        }
    };
    let dir = TempDir::new("slurm");
    let mut cluster = match Cluster::start(programs, dir.path()) {
        Ok(cluster) => cluster,
        Err(why) => return unavailable(&format!("the single-node Slurm did not start: {why}")),
    };

    check_arguments_and_rerun(&mut cluster, &dir);
    check_merged_frame(&mut cluster, &dir);
}

/// Runs `program ARGS` with no Slurm array task set and asserts the scripts' error contract:
/// exit code 1, nothing on stdout and one line on stderr starting with `prefix` and holding
/// `needle`.
fn assert_script_error(
    program: &Path,
    args: &[&str],
    env: &[(&str, &str)],
    prefix: &str,
    needle: &str,
) {
    let mut command = clean_command(program, None);
    command.args(args).envs(env.iter().copied());
    let output = output_within(command, CLIENT_TIMEOUT).unwrap_or_else(|e| panic!("{e}"));
    let context = format!("{} {args:?}: {}", program.display(), describe(&output));
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(output.status.code(), Some(1), "exit code of {context}");
    assert!(output.stdout.is_empty(), "stdout of {context}");
    assert_eq!(lines.len(), 1, "one line on stderr from {context}");
    assert!(
        lines[0].starts_with(prefix) && lines[0].contains(needle),
        "expected `{prefix}` ... `{needle}` from {context}"
    );
}

#[test]
fn submit_rejects_bad_arguments() {
    let dir = TempDir::new("slurm-arguments");
    let scene = repository().join("scenes/whitted.toml");
    let scene = scene.to_str().unwrap();
    let output = dir.join("frame.png");
    let output = output.to_str().unwrap();
    let luch_binary = env!("CARGO_BIN_EXE_luch");
    let submit = submit_script();
    let with = |n: &str, rest: &[&'static str]| -> Vec<String> {
        let mut args = vec![scene.to_owned(), n.to_owned(), output.to_owned()];
        args.extend(["--luch".to_owned(), luch_binary.to_owned()]);
        args.extend(rest.iter().map(|s| s.to_string()));
        args
    };
    let rows: Vec<(Vec<String>, &str)> = vec![
        (vec![], "expected SCENE N OUTPUT"),
        (with("0", &[]), "N must be a positive integer, got '0'"),
        (with("-2", &[]), "N must be a positive integer, got '-2'"),
        (with("1.5", &[]), "N must be a positive integer, got '1.5'"),
        (
            with("four", &[]),
            "N must be a positive integer, got 'four'",
        ),
        (with("4", &["--partition"]), "--partition needs a value"),
        (with("4", &["--nodes", "2"]), "unknown option '--nodes'"),
        (
            with("4", &["--", "-o", "x.png"]),
            "'-o' is set by the render jobs",
        ),
        (
            with("4", &["--", "--tile=1/2"]),
            "'--tile=1/2' is set by the render jobs",
        ),
        (
            vec![
                dir.join("none.toml").display().to_string(),
                "4".into(),
                output.into(),
            ],
            "is not a file",
        ),
        (
            vec![
                scene.into(),
                "4".into(),
                dir.join("frame.jpg").display().to_string(),
            ],
            "OUTPUT must end in .png or .exr",
        ),
        (
            vec![
                scene.into(),
                "4".into(),
                dir.join("no/frame.png").display().to_string(),
            ],
            "the directory of OUTPUT",
        ),
        (
            {
                let mut args = vec![scene.to_owned(), "4".into(), output.to_owned()];
                args.extend([
                    "--luch".to_owned(),
                    dir.join("no-luch").display().to_string(),
                ]);
                args
            },
            "is not an executable file",
        ),
    ];
    for (args, needle) in &rows {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_script_error(&submit, &args, &[], "submit: ", needle);
    }
    assert_eq!(
        cli_support::entries(dir.path()),
        Vec::<String>::new(),
        "a rejected submission must create nothing"
    );

    let scripts = repository().join("scripts/slurm");
    let render = scripts.join("render.sbatch");
    let tiles_dir = dir.path().to_str().unwrap();
    let env_luch = [("LUCH", luch_binary)];
    assert_script_error(
        &render,
        &[scene, "4", tiles_dir],
        &env_luch,
        "render.sbatch: ",
        "SLURM_ARRAY_TASK_ID is not set",
    );
    assert_script_error(
        &render,
        &[scene, "4", tiles_dir],
        &[("LUCH", luch_binary), ("SLURM_ARRAY_TASK_ID", "4")],
        "render.sbatch: ",
        "array task 4 is not a tile of 4",
    );
    assert_script_error(
        &render,
        &[scene, "x", tiles_dir],
        &env_luch,
        "render.sbatch: ",
        "N must be a positive integer",
    );
    assert_script_error(
        &scripts.join("merge.sbatch"),
        &[output, "0", tiles_dir],
        &env_luch,
        "merge.sbatch: ",
        "N must be a positive integer",
    );
    assert_script_error(
        &scripts.join("merge.sbatch"),
        &[output, "2", tiles_dir],
        &[("LUCH", "/nonexistent/luch")],
        "merge.sbatch: ",
        "not found",
    );
}
