//! The command-line fuzz harness: every command and every flag its
//! `--help` lists, each given odd values (NaN, infinities, 1e300, 1e-300,
//! zero, negatives, a number past 64 bits, text, a spreadsheet formula),
//! every file input given every odd kind of file (missing, empty, a folder,
//! `/dev/zero`, a FIFO, garbage, a sparse file past the size cap, a link to
//! nothing, a macOS `._` twin, a log saved by a spreadsheet), and every
//! results folder as a file. Each case is bounded in time and in memory
//! (4 GiB of address space) and must end with exit code 0, 2 or 3, no panic,
//! no abort; a refusal names its flag or file; and a case that exits 2
//! leaves the results folder exactly as it was, with nothing half-written.
//! First, every command that writes runs once on a full disk: exit 2, the
//! OS's "No space left on device" once, its results folder as it was.

use crate::support::{self, leftovers, snapshot, Camp};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Values every flag that takes one is tried with.
const ODD: [&str; 15] = [
    "nan",
    "inf",
    "-inf",
    "1e300",
    "-1e300",
    "1e-300",
    "0",
    "-1",
    "18446744073709551616",
    "",
    "x",
    "1,2",
    "=cmd|' /C calc'!A0",
    "1e6",
    "2",
];

/// Flags whose value is an input file.
const FILE_FLAGS: [&str; 10] = [
    "--calib",
    "--rig",
    "--voltage",
    "--protocol",
    "--model-file",
    "--table",
    "--force",
    "--intrinsics",
    "--compliance-log",
    "--map",
];

/// Each command's flags as its `--help` lists them: (flag, takes a value).
fn flags(cmd: &[&str]) -> Vec<(String, bool)> {
    let args: Vec<&str> = cmd.iter().copied().chain(["--help"]).collect();
    let (code, text, _) = support::tracker_within(&args, 30);
    assert_eq!(code, Some(0), "{args:?}");
    let mut v = Vec::new();
    for line in text.lines() {
        let t = line.trim_start();
        let t = t.strip_prefix("-q, ").unwrap_or(t);
        let Some(rest) = t.strip_prefix("--") else {
            continue;
        };
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
            .collect();
        if name == "help" || name == "version" || name == "quiet" {
            continue;
        }
        let takes = rest[name.len()..].trim_start().starts_with('<');
        v.push((format!("--{name}"), takes));
    }
    v
}

/// One case: the arguments, and what a refusal must name.
struct Case {
    args: Vec<String>,
    names: Vec<String>,
}

/// The inputs the cases share: a one-second run (no complete
/// activation: a quick, `unclear` result), its campaign, a finished
/// results folder and campaign table, and the odd files.
struct Inputs {
    dir: PathBuf,
    video: String,
    cam: String,
    rig: String,
    /// A compliance run: its video, force log and rig (with the rope).
    comp_video: String,
    rope_rig: String,
    force: String,
    camp: String,
    results: String,
    /// A campaign table of eight classified designs (the model's own
    /// angles), for `model fit`.
    table: String,
    /// Three runs' results and their capacitance logs, and the map fitted
    /// on them, for `selfsense`.
    sensed: String,
    logs: String,
    map: String,
    frames: String,
    odd_files: Vec<String>,
}

impl Inputs {
    fn make() -> Inputs {
        let c = Camp::get();
        let dir = support::scratch("fuzz-cli");
        let camp = c.copied_as("fuzz-cli-camp", &[]);
        let video = camp.join("runs/a18c30t150.mp4");
        support::cut_video(&c.dir.join("runs/a18c30t150.mp4"), 1.0, &video);
        let results = dir.join("finished");
        let (code, text) = support::batch_quietly(&camp, &results);
        assert!(matches!(code, Some(0) | Some(3)), "{text}");
        // `ODD` stands for the case's own folder of odd files (made for
        // each case: a command that writes where it is pointed, such as
        // synth into a folder that is missing, changes no other case's).
        let odd_files = [
            "ODD/missing.csv",
            "ODD/empty.csv",
            "ODD/a-folder",
            "/dev/zero",
            "ODD/fifo",
            "ODD/garbage.bin",
            "ODD/sparse.csv",
            "ODD/dangling.csv",
            "ODD/._twin.csv",
            "ODD/spreadsheet.csv",
        ]
        .iter()
        .map(|p| p.to_string())
        .collect();
        let rig = camp.join("calibration/rig.toml");
        // A compliance run (its rig has the rope), rendered small.
        let comp = dir.join("comp");
        let (code, text) = support::tracker_joined(
            &[
                "synth",
                comp.to_str().unwrap(),
                "--runs",
                "a18c30t150",
                "--duration",
                "0.3",
                "--fps",
                "15",
                "--stills",
                "0",
                "--handheld",
                "0",
                "--compliance",
                "a18c24t140",
                "--quiet",
            ],
            120,
        );
        assert_eq!(code, Some(0), "{text}");
        let rope_rig = comp.join("calibration/rig.toml");
        let force = comp.join("compliance/a18c24t140_force.csv");
        let sensed = sensed_campaign(&dir);
        let s = |p: PathBuf| p.to_string_lossy().into_owned();
        Inputs {
            map: s(sensed.join("results/selfsense/map.json")),
            logs: s(sensed.join("capacitance")),
            sensed: s(sensed.join("results")),
            video: s(video),
            cam: s(camp.join("calibration/camera.yml")),
            rig: s(rig),
            comp_video: s(comp.join("compliance/a18c24t140.mp4")),
            rope_rig: s(rope_rig),
            force: s(force),
            table: s(support::model_campaign_table(&dir)),
            results: s(results),
            frames: s(c.dir.join("calibration/frames")),
            camp: s(camp),
            odd_files,
            dir,
        }
    }

    /// Puts into a case's results folder the finished runs its command
    /// reads there.
    fn fill(&self, cmd: &str, out: &Path) {
        match cmd {
            "merge" | "overlay" => copy_dir(Path::new(&self.results), out),
            "selfsense fit" => copy_dir(Path::new(&self.sensed), out),
            _ => {}
        }
    }

    /// A command's arguments that run it quickly when nothing is odd;
    /// `OUT` stands for the case's results folder (no path has a space).
    fn base(&self, cmd: &str) -> Vec<String> {
        let (v, cam, rig) = (&self.video, &self.cam, &self.rig);
        let line = match cmd {
            "synth" => {
                "synth OUT --runs a15c18t135 --duration 0.3 --preset 540p --fps 10 --stills 0 --handheld 0 --quiet".into()
            }
            "calibrate" => format!(
                "calibrate {} --rig {rig} --intrinsics {cam} --out OUT/camera.yml",
                self.frames
            ),
            "analyse" => format!("analyse {v} --calib {cam} --rig {rig} --out OUT"),
            "bench" => "bench --dir OUT --duration 1 --rounds 1".into(),
            "model" => "model --params a15c18t135 --out OUT".into(),
            "model grid" => "model grid --c 18 --a 15 --t 1.35 --out OUT".into(),
            "model fit" => format!("model fit {} --free kappa --out OUT", self.table),
            "model moment" => {
                "model moment --params a15c18t135 --range=-5,5 --step 1 --out OUT".into()
            }
            "model optimise" => {
                "model optimise --a-range 15,15 --c-range 18,19 --t-range 1.35,1.35 --out OUT"
                    .into()
            }
            "batch" => format!("batch {} --calib {cam} --out OUT", self.camp),
            "merge" => "merge OUT".into(),
            "live" => format!("live {v} --calib {cam} --rig {rig} --out OUT/live"),
            "compliance" => format!(
                "compliance {} --load-cell {} --calib {cam} --rig {} --out OUT",
                self.comp_video, self.force, self.rope_rig
            ),
            "inspect" => {
                format!("inspect {v} --frame 0 --calib {cam} --rig {rig} --out OUT/inspect.png")
            }
            "overlay" => "overlay OUT/a18c30t150".into(),
            "boards" => format!("boards --rig {rig} --out OUT"),
            "selfsense fit" => format!("selfsense fit OUT --capacitance {}", self.logs),
            "selfsense predict" => format!(
                "selfsense predict {}/a15c18t135.csv --map {} --out OUT",
                self.logs, self.map
            ),
            _ => "completions bash".into(),
        };
        line.split_whitespace().map(String::from).collect()
    }
}

/// The odd files in `odd`: an empty file, a folder, garbage, a sparse file
/// past the size cap, a FIFO, a link to nothing, a macOS `._` twin (its
/// AppleDouble header), a log as a spreadsheet saves it (`;` between
/// fields, decimal commas), and `missing.csv` not made.
fn make_odd(odd: &Path) {
    std::fs::create_dir_all(odd.join("a-folder")).unwrap();
    std::os::unix::fs::symlink(odd.join("gone.csv"), odd.join("dangling.csv")).unwrap();
    std::fs::write(
        odd.join("._twin.csv"),
        [0x00, 0x05, 0x16, 0x07, 0x00, 0x02, 0x00, 0x00],
    )
    .unwrap();
    std::fs::write(
        odd.join("spreadsheet.csv"),
        "t_s;v_left_V;v_right_V;c_left_pF;c_right_pF;force_N\n0,0;0,0;0,0;55,1;54,9;0,001\n0,1;3000,0;0,0;56,2;54,8;0,002\n",
    )
    .unwrap();
    std::fs::write(odd.join("empty.csv"), "").unwrap();
    std::fs::write(odd.join("garbage.bin"), [0xff, 0x00, 0xfe, 0x13, 0x37]).unwrap();
    let sparse = std::fs::File::create(odd.join("sparse.csv")).unwrap();
    sparse.set_len(300 << 20).unwrap();
    let ok = std::process::Command::new("mkfifo")
        .arg(odd.join("fifo"))
        .status()
        .unwrap()
        .success();
    assert!(ok, "mkfifo");
}

/// A self-sensing campaign in `dir`/sensed: three short runs with their
/// capacitance logs, batched with the true camera, and the map fitted.
fn sensed_campaign(dir: &Path) -> PathBuf {
    let camp = dir.join("sensed");
    let c = camp.to_str().unwrap();
    let (code, text) = support::tracker_joined(
        &[
            "synth",
            c,
            "--runs",
            "a15c18t135,a18c18t135,a18c30t150",
            "--duration",
            "4",
            "--leadin",
            "1",
            "--fps",
            "15",
            "--stills",
            "0",
            "--handheld",
            "0",
            "--capacitance",
            "--quiet",
        ],
        120,
    );
    assert_eq!(code, Some(0), "{text}");
    support::truth_camera(false)
        .write(&camp.join("calibration/camera.yml"))
        .unwrap();
    let results = camp.join("results");
    let r = results.to_str().unwrap();
    let (code, text) = support::tracker_joined(&["batch", c, "--out", r, "--quiet"], 120);
    assert!(matches!(code, Some(0) | Some(3)), "{text}");
    let (code, text) = support::tracker_joined(&["selfsense", "fit", r, "--quiet"], 120);
    assert_eq!(code, Some(0), "{text}");
    camp
}

/// Every case: each flag with each odd value (or alone), each file
/// input and positional path with each odd file, each `--out` as a file.
fn cases(inp: &Inputs) -> Vec<(String, Case)> {
    let commands = [
        "synth",
        "calibrate",
        "analyse",
        "bench",
        "model",
        "model grid",
        "model fit",
        "model moment",
        "model optimise",
        "batch",
        "merge",
        "live",
        "compliance",
        "inspect",
        "overlay",
        "boards",
        "selfsense fit",
        "selfsense predict",
        "completions",
    ];
    let mut all = Vec::new();
    for cmd in commands {
        let words: Vec<&str> = cmd.split(' ').collect();
        let base = inp.base(cmd);
        let with = |extra: &[String], names: &[String]| Case {
            args: base.iter().cloned().chain(extra.iter().cloned()).collect(),
            names: names.to_vec(),
        };
        for (flag, takes) in flags(&words) {
            if !takes {
                all.push((
                    cmd.to_string(),
                    with(std::slice::from_ref(&flag), std::slice::from_ref(&flag)),
                ));
                continue;
            }
            let values: Vec<String> = if FILE_FLAGS.contains(&flag.as_str()) {
                inp.odd_files.clone()
            } else {
                ODD.iter().map(|s| s.to_string()).collect()
            };
            for v in values {
                // A value that names columns is named back by its parts.
                let mut names = vec![flag.clone(), file_name(&v)];
                names.extend(v.split(',').map(|p| format!("'{p}'")));
                // As FLAG=VALUE, so that a value such as -inf reaches the
                // flag's parser; a flag already in the base takes it there.
                let mut args = base.clone();
                let given = format!("{flag}={v}");
                match args.iter().position(|a| *a == flag) {
                    Some(i) if i + 1 < args.len() => {
                        args.splice(i..i + 2, [given]);
                    }
                    _ => args.push(given),
                }
                all.push((
                    cmd.to_string(),
                    Case {
                        args,
                        names: names.to_vec(),
                    },
                ));
            }
        }
        // The first positional path (the video, frames, campaign, table,
        // run or rig), as each odd file.
        let pos = words.len();
        if base.len() > pos && cmd != "completions" && cmd != "model" {
            for f in &inp.odd_files {
                let mut args = base.clone();
                args[pos] = f.clone();
                all.push((
                    cmd.to_string(),
                    Case {
                        args,
                        names: vec![file_name(f)],
                    },
                ));
            }
        }
    }
    all
}

/// What a refusal of a file must name: its file name.
fn file_name(v: &str) -> String {
    Path::new(v)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| v.to_string())
}

/// Runs one case in its own results folder (a sentinel file in it);
/// returns the seconds it took and a failure description, if any.
fn run_case(k: usize, cmd: &str, case: &Case, inp: &Inputs) -> (f64, Option<String>) {
    let start = Instant::now();
    let failure = check_case(k, cmd, case, inp);
    (start.elapsed().as_secs_f64(), failure)
}

fn check_case(k: usize, cmd: &str, case: &Case, inp: &Inputs) -> Option<String> {
    let out = inp.dir.join(format!("case{k}"));
    std::fs::create_dir_all(&out).unwrap();
    // Finished runs in the folder of the commands that read them.
    inp.fill(cmd, &out);
    std::fs::write(out.join("keep.txt"), "an earlier result").unwrap();
    let odd = inp.dir.join(format!("odd{k}"));
    make_odd(&odd);
    let (o, d) = (out.to_string_lossy(), odd.to_string_lossy());
    let args: Vec<String> = case
        .args
        .iter()
        .map(|a| a.replace("OUT", &o).replace("ODD", &d))
        .collect();
    let before = snapshot(&out);
    // In the case's own folder: an output named by a relative odd value
    // (`--out=-1`) lands there, not in the repository.
    let (code, text, secs) = bounded(&args, &out, 90);
    let shown = format!("case {k} `tracker {}` ({secs:.1} s)", args.join(" "));
    let why = match code {
        None => Some("did not end in time, or ended by a signal".to_string()),
        Some(0) | Some(2) | Some(3) if text.contains("panicked") => Some("panicked".into()),
        Some(0) | Some(2) | Some(3) if text.contains("memory allocation") => {
            Some("ran out of memory".into())
        }
        Some(0) | Some(2) | Some(3) => None,
        Some(c) => Some(format!("exit code {c}")),
    };
    if let Some(w) = why {
        return Some(format!("{shown}: {w}: {text}"));
    }
    if !leftovers(&out).is_empty() {
        return Some(format!("{shown}: left {:?}", leftovers(&out)));
    }
    if std::fs::read_to_string(out.join("keep.txt"))
        .ok()
        .as_deref()
        != Some("an earlier result")
    {
        return Some(format!("{shown}: the earlier result was removed"));
    }
    if code == Some(2) {
        if !case
            .names
            .iter()
            .any(|n| !n.is_empty() && text.contains(n.as_str()))
        {
            return Some(format!(
                "{shown}: the refusal names none of {:?}: {text}",
                case.names
            ));
        }
        if unlocked(snapshot(&out)) != unlocked(before) {
            return Some(format!(
                "{shown}: exit 2 changed the results folder: {text}"
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&odd);
    None
}

/// A folder's snapshot without its locks' empty files: they stay
/// (docs/safety.md) and are no output.
fn unlocked(files: Vec<(String, Vec<u8>)>) -> Vec<(String, Vec<u8>)> {
    let is_lock = |name: &str| {
        let file = name.rsplit('/').next().unwrap_or(name);
        file.starts_with('.') && (file.ends_with(".lock") || file.ends_with(".run-lock"))
    };
    files.into_iter().filter(|f| !is_lock(&f.0)).collect()
}

fn copy_dir(from: &Path, to: &Path) {
    for (rel, bytes) in snapshot(from) {
        let p = to.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}

/// Runs the tracker in `cwd` with at most 4 GiB of address space and
/// `limit_s` seconds: exit code (None if killed), stdout and stderr, seconds taken.
fn bounded(args: &[String], cwd: &Path, limit_s: u64) -> (Option<i32>, String, f64) {
    use std::os::unix::process::CommandExt;
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_tracker"));
    cmd.args(args)
        .current_dir(cwd)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped());
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between
    // fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: 4 << 30,
                rlim_max: 4 << 30,
            };
            libc::setrlimit(libc::RLIMIT_AS, &lim);
            Ok(())
        });
    }
    let start = Instant::now();
    let mut child = cmd.spawn().unwrap();
    let drain = |r: Box<dyn std::io::Read + Send>| {
        std::thread::spawn(move || {
            let mut r = r;
            let mut b = Vec::new();
            let _ = r.read_to_end(&mut b);
            String::from_utf8_lossy(&b).into_owned()
        })
    };
    let out = drain(Box::new(child.stdout.take().unwrap()));
    let err = drain(Box::new(child.stderr.take().unwrap()));
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > Duration::from_secs(limit_s) {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let text = out.join().unwrap() + &err.join().unwrap();
    let secs = start.elapsed().as_secs_f64();
    (status.and_then(|s| s.code()), text, secs)
}

/// Every command that writes, run as its base on a full disk: a tmpfs in
/// a mount namespace of its own, each command's results folder filled
/// with what it reads and a sentinel first, then the disk filled to its
/// last block. `$MNT` stands for the mount.
const FULL_DISK: &str = r#"
set -u
work=$1 size_mb=$2
mnt=$work/mnt
mkdir -p "$mnt"
mount -t tmpfs -o size=${size_mb}m tmpfs "$mnt" || exit 90
cp -a "$work/filled/." "$mnt/" || exit 91
dd if=/dev/zero of="$mnt/fill" bs=4k 2>/dev/null
k=0
while IFS= read -r line; do
  eval "set -- $line"
  "$@" > "$work/case$k.txt" 2>&1 < /dev/null
  echo $? > "$work/case$k.rc"
  k=$((k + 1))
done < "$work/commands"
rm -f "$mnt/fill"
cp -a "$mnt/." "$work/after/"
"#;

/// The commands that write, each on a full disk: exit 2, the OS's reason
/// once, and its results folder as it was (lock files aside).
fn full_disk_sweep(inp: &Inputs, commands: &[&str]) {
    let work = inp.dir.join("full-disk");
    let (filled, mnt) = (work.join("filled"), work.join("mnt"));
    std::fs::create_dir_all(work.join("after")).unwrap();
    // (`completions` and `model optimise` print, and write nothing.)
    let writers: Vec<&str> = commands
        .iter()
        .copied()
        .filter(|c| !matches!(*c, "completions" | "model optimise"))
        .collect();
    let mut lines = String::new();
    for (k, cmd) in writers.iter().enumerate() {
        let out = filled.join(format!("out{k}"));
        std::fs::create_dir_all(&out).unwrap();
        inp.fill(cmd, &out);
        std::fs::write(out.join("keep.txt"), "an earlier result").unwrap();
        let o = mnt.join(format!("out{k}")).to_string_lossy().into_owned();
        let args: Vec<String> = inp.base(cmd).iter().map(|a| a.replace("OUT", &o)).collect();
        lines += &format!("'{}' {}\n", env!("CARGO_BIN_EXE_tracker"), args.join(" "));
    }
    std::fs::write(work.join("commands"), lines).unwrap();
    let used: usize = snapshot(&filled).iter().map(|f| f.1.len() + 8192).sum();
    std::fs::write(work.join("full-disk.sh"), FULL_DISK).unwrap();
    let status = std::process::Command::new("unshare")
        .args(["--map-root-user", "--mount", "bash"])
        .arg(work.join("full-disk.sh"))
        .arg(&work)
        .arg((used / (1 << 20) + 4).to_string())
        .status()
        .expect("unshare (util-linux) runs the full-disk sweep");
    assert!(
        status.success(),
        "the sweep could not mount its tmpfs: {status}"
    );
    let mut failures = Vec::new();
    for (k, cmd) in writers.iter().enumerate() {
        let read = |f: String| std::fs::read_to_string(work.join(f)).unwrap_or_default();
        let (rc, text) = (read(format!("case{k}.rc")), read(format!("case{k}.txt")));
        let out = format!("out{k}");
        let kept = unlocked(snapshot(&filled.join(&out)))
            == unlocked(snapshot(&work.join("after").join(&out)));
        if rc.trim() != "2" || text.matches("No space left on device").count() != 1 || !kept {
            failures.push(format!(
                "{cmd}: exit {}, folder kept {kept}: {text}",
                rc.trim()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "on a full disk:\n{}",
        failures.join("\n")
    );
}

#[test]
fn every_command_and_flag_survives_odd_values_and_odd_files() {
    // Nothing a case writes may land in the repository.
    let repo = || -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(env!("CARGO_MANIFEST_DIR"))
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let repo_before = repo();
    let inp = Inputs::make();
    let all = cases(&inp);
    // Each command's base runs (else its cases would all be refused for
    // the base's own sake).
    let mut commands: Vec<&str> = all.iter().map(|c| c.0.as_str()).collect();
    commands.dedup();
    for &cmd in &commands {
        let out = inp.dir.join(format!("base-{}", cmd.replace(' ', "-")));
        std::fs::create_dir_all(&out).unwrap();
        inp.fill(cmd, &out);
        let o = out.to_string_lossy().into_owned();
        let args: Vec<String> = inp.base(cmd).iter().map(|a| a.replace("OUT", &o)).collect();
        let (code, text, _) = bounded(&args, &out, 120);
        assert!(
            matches!(code, Some(0) | Some(3)),
            "the base {args:?}: {text}"
        );
    }
    full_disk_sweep(&inp, &commands);
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    // Each command's cases and their seconds.
    let per_command = Mutex::new(std::collections::BTreeMap::<String, (usize, f64)>::new());
    std::thread::scope(|s| {
        for _ in 0..3 {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some((cmd, case)) = all.get(k) else { break };
                let (secs, failure) = run_case(k, cmd, case, &inp);
                let mut counts = per_command.lock().unwrap();
                let c = counts.entry(cmd.clone()).or_default();
                *c = (c.0 + 1, c.1 + secs);
                drop(counts);
                if let Some(f) = failure {
                    failures.lock().unwrap().push(f);
                }
            });
        }
    });
    let failures = failures.into_inner().unwrap();
    eprintln!("{} cases (command: cases, seconds):", all.len());
    for (cmd, (n, secs)) in per_command.into_inner().unwrap() {
        eprintln!("  {cmd}: {n}, {secs:.0} s");
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        all.len(),
        failures.join("\n")
    );
    assert!(all.len() >= 1000, "only {} cases", all.len());
    assert_eq!(repo(), repo_before, "a case wrote into the repository");
}
