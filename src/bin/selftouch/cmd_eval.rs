//! `selftouch eval [--takes DIR|FILE] [--avatars DIR|FILE] [--truth DIR]
//! [--methods …] [--offline] [--clearance] [--json] [--jobs N] [--stride N]`:
//! every take on every avatar with every method, measured by
//! [`selftouch::eval`]; a table (or JSON records) on stdout, progress on
//! stderr. A take's truth is `DIR/NAME.contacts.json` with `--truth DIR`,
//! else `NAME.contacts.json` beside the take, else detected on the
//! performer's body mesh.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use crate::args::Args;
use selftouch::eval::{
    evaluate, read_contacts, EvalOptions, EvalRecord, PerformerSource, PreparedAvatar,
    PreparedTake, DEFAULT_MESH_STRIDE,
};
use selftouch::generate::{generate, GeneratedBody, Morphology};
use selftouch::solve::Method;
use selftouch::{Avatar, Take};

/// Usage lines.
pub const USAGE: &str = "  eval [--takes DIR|FILE] [--avatars DIR|FILE] [--truth DIR] [--methods egocentric,direct,scaled-ik] [--offline] [--clearance] [--json] [--jobs N] [--stride N]\n                            measure every take on every avatar with every method (defaults: assets/takes, assets/avatars; mesh metrics every 6th frame; --truth: NAME.contacts.json files read from DIR first, e.g. tests/truth; --clearance: with the solver's arm clearance)\n";

const TAKE_EXT: &[&str] = &["bvh", "vrma"];
const AVATAR_EXT: &[&str] = &["glb", "gltf", "vrm"];

fn list(path: &Path, exts: &[&str], what: &str) -> Result<Vec<PathBuf>, String> {
    if path.is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    if !path.is_dir() {
        let hint = if path.starts_with("assets") && !Path::new("assets").is_dir() {
            " (no assets/ folder here: run `selftouch generate` or pass the folder)"
        } else {
            ""
        };
        return Err(format!("{what} '{}' not found{hint}", path.display()));
    }
    let mut out: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| format!("{}: {e}", path.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| exts.contains(&e.to_ascii_lowercase().as_str()))
        })
        .collect();
    out.sort();
    if out.is_empty() {
        return Err(format!(
            "no {what} ({}) in '{}'",
            exts.join(", "),
            path.display()
        ));
    }
    Ok(out)
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map_or("unnamed".into(), |s| s.to_string_lossy().into_owned())
}

/// Runs `work(i)` for `i in 0..count` on `jobs` threads, in any order,
/// printing `label(i)` as progress; results in index order.
fn parallel<T: Send>(
    count: usize,
    jobs: usize,
    phase: &str,
    label: &(dyn Fn(usize) -> String + Sync),
    work: &(dyn Fn(usize) -> T + Sync),
) -> Vec<T> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<T>>> = Mutex::new((0..count).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1).min(count.max(1)) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= count {
                    break;
                }
                let t0 = Instant::now();
                let r = work(i);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                eprintln!(
                    "[{phase} {d}/{count}] {} ({:.1} s)",
                    label(i),
                    t0.elapsed().as_secs_f32()
                );
                if let Ok(mut g) = results.lock() {
                    g[i] = Some(r);
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .map(|r| r.expect("every index is worked once"))
        .collect()
}

struct TakeFile {
    take: Take,
    contacts: Option<PathBuf>,
}

fn load_takes(path: &Path, truth_dir: Option<&Path>) -> Result<Vec<TakeFile>, String> {
    let mut out = Vec::new();
    for p in list(path, TAKE_EXT, "takes")? {
        // The reader's errors already name the file.
        let takes =
            selftouch::io::read_takes_path(&p, &Default::default()).map_err(|e| e.to_string())?;
        let c = p.with_file_name(format!("{}.contacts.json", stem(&p)));
        let single = takes.len() == 1;
        for mut t in takes {
            if single || t.name.is_empty() {
                t.name = stem(&p);
            }
            let from_dir = truth_dir
                .map(|d| d.join(format!("{}.contacts.json", t.name)))
                .filter(|c| c.is_file());
            out.push(TakeFile {
                contacts: from_dir.or_else(|| (single && c.is_file()).then(|| c.clone())),
                take: t,
            });
        }
    }
    Ok(out)
}

/// The performer avatar for project takes: `performer.glb` beside the
/// avatars, beside the takes (`../avatars`), or in `assets/avatars`.
fn find_performer(avatars: &Path, takes: &Path) -> Option<PathBuf> {
    let dir = |p: &Path| {
        if p.is_dir() {
            p.to_path_buf()
        } else {
            p.parent().map(Path::to_path_buf).unwrap_or_default()
        }
    };
    [
        dir(avatars).join("performer.glb"),
        dir(takes).join("../avatars/performer.glb"),
        PathBuf::from("assets/avatars/performer.glb"),
    ]
    .into_iter()
    .find(|p| p.is_file())
}

fn fmt(v: Option<f32>, scale: f32, prec: usize) -> String {
    v.map_or("-".into(), |x| format!("{:.*}", prec, x * scale))
}

/// Mean of `get` over `records`, ignoring nulls.
fn mean(records: &[&EvalRecord], get: &dyn Fn(&EvalRecord) -> Option<f32>) -> Option<f32> {
    let v: Vec<f32> = records
        .iter()
        .filter_map(|r| get(r))
        .filter(|x| x.is_finite())
        .collect();
    (!v.is_empty()).then(|| v.iter().sum::<f32>() / v.len() as f32)
}

fn print_table(records: &[EvalRecord]) {
    let tw = records
        .iter()
        .map(|r| r.take.len())
        .max()
        .unwrap_or(4)
        .max(4);
    let aw = records
        .iter()
        .map(|r| r.avatar.len())
        .max()
        .unwrap_or(6)
        .max(6);
    println!(
        "{:<tw$} {:<aw$} {:<11} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>7}",
        "take", "avatar", "method", "recall", "coarse", "loc cm", "false", "pen %", "pen cm",
        "fpen %", "jitter", "skate", "dist°", "frames", "µs"
    );
    for r in records {
        println!(
            "{:<tw$} {:<aw$} {:<11} {:>6} {:>6} {:>6} {:>6.2} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>7}",
            r.take,
            r.avatar,
            r.method,
            fmt(r.contact_recall, 1.0, 2),
            fmt(r.contact_recall_coarse, 1.0, 2),
            fmt(r.location_error_cm, 1.0, 1),
            r.false_contacts,
            fmt(r.penetration_ratio, 100.0, 2),
            fmt(r.penetration_max_cm, 1.0, 1),
            fmt(r.finger_penetration_ratio, 100.0, 2),
            fmt(r.jitter_ratio, 1.0, 2),
            fmt(r.foot_skate_cm_s, 1.0, 2),
            fmt(r.distortion_deg, 1.0, 1),
            r.frames,
            fmt(r.solve_median_us, 1.0, 0),
        );
    }
    // The summary, shaped like the paper's Table 1: columns all, each
    // avatar, each take kind; rows metric × method (means over records).
    type Group = (String, Box<dyn Fn(&EvalRecord) -> bool>);
    let mut groups: Vec<Group> = vec![("all".into(), Box::new(|_| true))];
    let mut avatars: Vec<String> = records.iter().map(|r| r.avatar.clone()).collect();
    avatars.dedup();
    avatars.sort();
    avatars.dedup();
    for a in avatars {
        let a2 = a.clone();
        groups.push((a, Box::new(move |r| r.avatar == a2)));
    }
    let mut kinds: Vec<String> = records.iter().map(|r| r.kind.clone()).collect();
    kinds.sort();
    kinds.dedup();
    for k in kinds {
        let k2 = k.clone();
        groups.push((k, Box::new(move |r| r.kind == k2)));
    }
    let mut methods: Vec<String> = Vec::new();
    for r in records {
        if !methods.contains(&r.method) {
            methods.push(r.method.clone());
        }
    }
    type Getter = fn(&EvalRecord) -> Option<f32>;
    let metrics: [(&str, Getter, f32, usize); 5] = [
        ("contact recall", |r| r.contact_recall, 1.0, 2),
        ("penetration %", |r| r.penetration_ratio, 100.0, 2),
        ("penetration max cm", |r| r.penetration_max_cm, 1.0, 1),
        ("jitter ratio", |r| r.jitter_ratio, 1.0, 2),
        ("foot skate cm/s", |r| r.foot_skate_cm_s, 1.0, 2),
    ];
    println!();
    print!("{:<32}", "summary (means)");
    for (g, _) in &groups {
        print!(" {:>12}", g);
    }
    println!();
    for (name, get, scale, prec) in metrics {
        for m in &methods {
            print!("{:<32}", format!("{name} · {m}"));
            for (_, keep) in &groups {
                let sel: Vec<&EvalRecord> = records
                    .iter()
                    .filter(|r| &r.method == m && keep(r))
                    .collect();
                print!(" {:>12}", fmt(mean(&sel, &|r| get(r)), scale, prec));
            }
            println!();
        }
    }
}

/// Runs the subcommand.
pub fn run(raw: &[String]) -> Result<(), crate::args::Failure> {
    let args = Args::parse(
        raw,
        &["takes", "avatars", "truth", "methods", "jobs", "stride"],
    )?;
    args.only(&[
        "takes",
        "truth",
        "avatars",
        "methods",
        "offline",
        "clearance",
        "json",
        "jobs",
        "stride",
    ])?;
    let takes_path = PathBuf::from(args.value(&["takes"]).unwrap_or("assets/takes"));
    let avatars_path = PathBuf::from(args.value(&["avatars"]).unwrap_or("assets/avatars"));
    let methods: Vec<Method> = args
        .value(&["methods"])
        .unwrap_or("egocentric,direct,scaled-ik")
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| {
            s.trim()
                .parse()
                .map_err(|e: selftouch::Error| e.to_string())
        })
        .collect::<Result<_, _>>()?;
    if methods.is_empty() {
        return Err(crate::args::Failure::Usage(
            "--methods names no method".into(),
        ));
    }
    let num = |k: &str, d: usize| -> Result<usize, String> {
        match args.value(&[k]) {
            None => Ok(d),
            Some(v) => v
                .parse::<usize>()
                .ok()
                .filter(|&n| n > 0)
                .ok_or_else(|| format!("--{k} needs a whole number > 0, got '{v}'")),
        }
    };
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    let jobs = num("jobs", cores)?;
    let stride = num("stride", DEFAULT_MESH_STRIDE)?;
    let offline = args.flag("offline");
    let clearance = args.flag("clearance");
    let t_start = Instant::now();

    // Inputs.
    let truth_dir = args.value(&["truth"]).map(PathBuf::from);
    if let Some(d) = &truth_dir {
        if !d.is_dir() {
            return Err(crate::args::Failure::Usage(format!(
                "--truth '{}' is not a folder",
                d.display()
            )));
        }
    }
    let take_files = load_takes(&takes_path, truth_dir.as_deref())?;
    if let Some(d) = &truth_dir {
        let n = take_files
            .iter()
            .filter(|t| t.contacts.as_ref().is_some_and(|c| c.starts_with(d)))
            .count();
        eprintln!("eval: {n} truth file(s) from '{}'", d.display());
    }
    let performer_path = find_performer(&avatars_path, &takes_path);
    let explicit_avatar_file = avatars_path.is_file();
    let avatar_files: Vec<PathBuf> = list(&avatars_path, AVATAR_EXT, "avatars")?
        .into_iter()
        .filter(|p| explicit_avatar_file || Some(p) != performer_path.as_ref())
        .collect();
    let performer: Option<(Avatar, GeneratedBody)> = match &performer_path {
        Some(p) => {
            let a = selftouch::io::read_avatar_path(p).map_err(|e| e.to_string())?;
            let g = generate(
                &Morphology::preset("performer").expect("preset"),
                "performer",
            )
            .map_err(|e| e.to_string())?;
            Some((a, g))
        }
        None => None,
    };
    eprintln!(
        "eval: {} take(s), {} avatar(s), {} method(s), {}, mesh stride {stride}, {jobs} thread(s){}",
        take_files.len(),
        avatar_files.len(),
        methods.len(),
        if offline { "offline" } else { "live" },
        if cfg!(debug_assertions) {
            " — debug build: slow, timings not representative"
        } else {
            ""
        }
    );

    // Preparation, in parallel.
    let avatars: Vec<Result<PreparedAvatar, String>> = parallel(
        avatar_files.len(),
        jobs,
        "avatar",
        &|i| stem(&avatar_files[i]),
        &|i| {
            let p = &avatar_files[i];
            let a = selftouch::io::read_avatar_path(p).map_err(|e| e.to_string())?;
            PreparedAvatar::new(&stem(p), a).map_err(|e| format!("{}: {e}", p.display()))
        },
    );
    let prepared_takes: Vec<Result<PreparedTake, String>> = parallel(
        take_files.len(),
        jobs,
        "take",
        &|i| take_files[i].take.name.clone(),
        &|i| {
            let tf = &take_files[i];
            let truth = match &tf.contacts {
                Some(c) => {
                    let text =
                        std::fs::read_to_string(c).map_err(|e| format!("{}: {e}", c.display()))?;
                    Some(
                        read_contacts(&text, tf.take.frames.len())
                            .map_err(|e| format!("{}: {e}", c.display()))?,
                    )
                }
                None => None,
            };
            let source = match &performer {
                Some((a, g)) => PerformerSource::Avatar {
                    avatar: a,
                    generated: Some(g),
                },
                None => PerformerSource::Skeleton,
            };
            PreparedTake::new(tf.take.clone(), truth, source, stride).map_err(|e| e.to_string())
        },
    );
    let mut failures: Vec<String> = Vec::new();
    let ok_avatars: Vec<&PreparedAvatar> = avatars
        .iter()
        .filter_map(|a| {
            a.as_ref()
                .map_err(|e| failures.push(format!("avatar skipped: {e}")))
                .ok()
        })
        .collect();
    let ok_takes: Vec<&PreparedTake> = prepared_takes
        .iter()
        .filter_map(|t| {
            t.as_ref()
                .map_err(|e| failures.push(format!("take skipped: {e}")))
                .ok()
        })
        .collect();
    for f in &failures {
        eprintln!("eval: {f}");
    }

    // Jobs: take × avatar × method.
    let mut work: Vec<(usize, usize, Method)> = Vec::new();
    for t in 0..ok_takes.len() {
        for a in 0..ok_avatars.len() {
            for &m in &methods {
                work.push((t, a, m));
            }
        }
    }
    let label = |i: usize| {
        let (t, a, m) = work[i];
        format!(
            "{} on {} ({})",
            ok_takes[t].take.name,
            ok_avatars[a].name,
            m.name()
        )
    };
    let results = parallel(work.len(), jobs, "job", &label, &|i| {
        let (t, a, method) = work[i];
        evaluate(
            ok_takes[t],
            ok_avatars[a],
            &EvalOptions {
                method,
                offline,
                clearance,
            },
        )
        .map_err(|e| e.to_string())
    });
    let mut records = Vec::new();
    for r in results {
        match r {
            Ok(rec) => records.push(rec),
            Err(e) => {
                eprintln!("eval: job failed: {e}");
                failures.push(e);
            }
        }
    }
    eprintln!(
        "eval: {} record(s), {} failure(s), {:.1} s",
        records.len(),
        failures.len(),
        t_start.elapsed().as_secs_f32()
    );
    if args.flag("json") {
        println!(
            "{}",
            serde_json::to_string_pretty(&records).map_err(|e| e.to_string())?
        );
    } else {
        print_table(&records);
    }
    if records.is_empty() {
        return Err(format!(
            "no take × avatar × method could be evaluated{}",
            failures
                .first()
                .map_or(String::new(), |f| format!(" (first failure: {f})"))
        )
        .into());
    }
    Ok(())
}
