//! What the benches share: running in the Python extension's environment.

/// The environment `mdgsim/__init__.py` sets before loading the extension.
pub const EXTENSION_ENV: [(&str, &str); 3] = [
    ("CANDLE_NUM_THREADS", "1"),
    ("MIMALLOC_PURGE_DELAY", "-1"),
    ("MIMALLOC_RESERVE_OS_MEMORY", "1GiB"),
];

/// Runs `benches` in the extension's environment: where a variable of
/// [`EXTENSION_ENV`] is unset, runs this bench again with the defaults set
/// (mimalloc reads them at load, candle at its first operation), so that
/// it measures what users run. Set a variable to measure another setting.
///
/// `RAYON_NUM_THREADS` is set too, to the size rayon's pool takes by
/// default, as the extension does: candle otherwise reads /proc/cpuinfo for
/// every matrix product.
pub fn run_in_extension_env(benches: fn()) {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .to_string();
    let rayon = [("RAYON_NUM_THREADS", threads.as_str())];
    let missing: Vec<_> = EXTENSION_ENV
        .iter()
        .chain(&rayon)
        .filter(|(k, _)| std::env::var_os(k).is_none())
        .collect();
    if !missing.is_empty() {
        let exe = std::env::current_exe().expect("the bench's own path");
        let status = std::process::Command::new(exe)
            .args(std::env::args_os().skip(1))
            .envs(missing.iter().map(|(k, v)| (*k, *v)))
            .status()
            .expect("the bench runs itself");
        std::process::exit(status.code().unwrap_or(1));
    }
    benches();
    criterion::Criterion::default()
        .configure_from_args()
        .final_summary();
}
