//! A system kind of a library user's (`LinearDrag`, `examples/custom_kind.rs`) is read from
//! RON, checked, located and resumed like a bundled kind, and an unknown kind is refused with
//! the list of the registered ones.

#[path = "../examples/custom_kind.rs"]
#[allow(dead_code)] // its `main` is the example's, not the test's
mod custom_kind;

use grist::core::GlobalScalars;
use grist::scenario::{Kinds, Runner, Silent};

fn text() -> String {
    std::fs::read_to_string(custom_kind::scenario()).unwrap()
}

fn out(tag: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("grist_custom_kind_{tag}_{}", std::process::id()))
}

/// The bead falls at `m·g/c` within 0.1 %: the user's plugin ran in the step. The energy it
/// lost, `m·g·Δz`, is its kinetic energy plus what the drag dissipated, within 1e-4 (the drag
/// sees the half-step velocity; measured 1.3e-5).
#[test]
fn the_custom_kind_runs_from_ron() {
    let out = out("run");
    let f = custom_kind::fall(&out).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    assert!(
        (f.v - f.terminal).abs() < 1e-3 * f.terminal.abs(),
        "{} {}",
        f.v,
        f.terminal
    );
    let balance = (f.potential - f.kinetic - f.dissipated) / f.potential;
    eprintln!("energy balance {balance:.2e}");
    assert!(balance.abs() < 1e-4, "{balance}");
}

/// Without the registration the kind is unknown, and the message lists what is registered;
/// with it, the message lists `LinearDrag` too.
#[test]
fn an_unknown_kind_is_refused_with_the_registered_kinds() {
    let file = custom_kind::scenario();
    let e = grist::scenario::load_str(&file, &text(), None)
        .err()
        .unwrap();
    let d = &e.diagnostics[0];
    assert_eq!(d.position, Some((16, 9)));
    assert!(
        d.message.contains("unknown system kind `LinearDrag`")
            && d.message
                .contains("Gravity, Contacts, Remove, Inventory, DumpParticles"),
        "{}",
        d.message
    );
    let renamed = text().replace("LinearDrag(", "LinearDrug(");
    let e = grist::scenario::load_str_with(&file, &renamed, None, &custom_kind::kinds())
        .err()
        .unwrap();
    assert!(
        e.to_string().contains("Residence, Restart, LinearDrag"),
        "{e}"
    );
}

/// The kind's own checks and `ron`'s are reported at the keyword's `line:column`.
#[test]
fn the_custom_kind_is_checked_and_located() {
    let file = custom_kind::scenario();
    let kinds = custom_kind::kinds();
    let cases = [
        (
            "c: 1e-4",
            "c: -1",
            (16, 35),
            "invalid `systems[1].c`: must be >= 0 kg/s",
        ),
        (
            "c: 1e-4",
            "c: 1e-4, colour: 3",
            (16, 41),
            "Unexpected field named `colour`",
        ),
        (
            "c: 1e-4",
            "",
            (16, 32),
            "Unexpected missing field named `c`",
        ),
        ("id: \"drag\"", "id: 3", (16, 24), "Expected string"),
    ];
    for (from, to, at, message) in cases {
        let bad = text().replace(from, to);
        let e = grist::scenario::load_str_with(&file, &bad, None, &kinds)
            .err()
            .unwrap_or_else(|| panic!("{to}: accepted"));
        let d = &e.diagnostics[0];
        assert!(d.message.contains(message), "{to}: {}", d.message);
        assert_eq!(d.position, Some(at), "{to}: {}", d.message);
    }
}

/// A run with the custom kind resumes from a restart file read with the same kinds, and a
/// resume without them is refused at the kind. The kind's own saved state (the dissipated
/// energy, section `drag:drag`) continues: the resumed run ends with the same sum to the bit.
#[test]
fn a_run_with_the_custom_kind_resumes() {
    let out = out("resume");
    let file = custom_kind::scenario();
    let stages = "stages: [Run(steps: 20000)]";
    let split =
        "stages: [Run(steps: 10000), WriteRestart(path: \"half.restart\"), Run(steps: 10000)]";
    let text = text().replace(stages, split);
    let kinds = custom_kind::kinds();
    let loaded = grist::scenario::load_str_with(&file, &text, Some(&out), &kinds).unwrap();
    let mut whole = Runner::new(loaded, 1).unwrap();
    whole.run(&mut Silent).unwrap();
    let end = whole.sim.state_hash();
    let dissipated = |r: &Runner| {
        r.sim
            .world()
            .resource::<GlobalScalars>()
            .get("drag.dissipated")
    };
    let total = dissipated(&whole).unwrap();
    let restart = out.join("half.restart");
    let saved = grist::scenario::restart::read(&restart).unwrap();
    let section = saved
        .world
        .sections
        .iter()
        .find(|s| s.key == "drag:drag")
        .unwrap();
    let half: f64 = ron::from_str(&section.data).unwrap();
    assert!(half > 0.0 && half < 0.6 * total, "{half} of {total}");
    let refused = Runner::resume(&restart, Some(&out.join("plain")), 1)
        .err()
        .unwrap();
    assert!(
        refused
            .to_string()
            .contains("unknown system kind `LinearDrag`"),
        "{refused}"
    );
    let mut resumed = Runner::resume_with(&restart, Some(&out.join("again")), 1, &kinds).unwrap();
    resumed.run(&mut Silent).unwrap();
    assert_eq!(resumed.sim.state_hash(), end);
    assert_eq!(
        dissipated(&resumed).map(f64::to_bits),
        Some(total.to_bits())
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// The kind's reference page is checked as the bundled kinds' pages are.
#[test]
fn the_custom_kind_has_its_reference_page() {
    let page = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/custom_kind/LinearDrag.md"),
    )
    .unwrap();
    let kinds = custom_kind::kinds();
    assert_eq!(
        kinds.page_problems("LinearDrag", &page),
        Vec::<String>::new()
    );
    // The check can fail: a page without the `c` row is refused.
    let without_c: String = page
        .lines()
        .filter(|l| !l.starts_with("| `c`"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_eq!(kinds.page_problems("LinearDrag", &without_c).len(), 1);
    assert_eq!(Kinds::bundled().page_problems("LinearDrag", &page).len(), 1);
}

/// The schedule the book's chapter shows is the one the scenario builds.
#[test]
fn the_book_shows_the_schedule_the_custom_kind_builds() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let page = std::fs::read_to_string(root.join("book/src/custom_kind.md")).unwrap();
    let loaded =
        grist::scenario::load_with(&custom_kind::scenario(), None, &custom_kind::kinds()).unwrap();
    let sim = loaded.build(1).unwrap();
    let table = grist::core::schedule_table(sim.schedule());
    assert!(table.contains("drag             LinearDrag"), "{table}");
    assert!(
        page.contains(&table),
        "book/src/custom_kind.md shows another schedule:\n{table}"
    );
}
