//! Guards against what surrounds the code: a library we call that panics on garbled input
//! (caught without its message reaching the terminal; the caller turns it into one clean error
//! line), and a closed stdout.

use std::cell::Cell;
use std::panic::UnwindSafe;
use std::sync::Once;

thread_local! {
    static QUIET: Cell<bool> = const { Cell::new(false) };
}
static HOOK: Once = Once::new();

/// Runs `f`, returning its value, or the panic's message (its first line) if it panicked.
/// The panic hook prints nothing for a panic on this thread while `f` runs; panics elsewhere
/// are reported as before.
pub fn catch_quietly<T>(f: impl FnOnce() -> T + UnwindSafe) -> Result<T, String> {
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(Cell::get) {
                previous(info)
            }
        }));
    });
    let was = QUIET.with(|q| q.replace(true));
    let r = std::panic::catch_unwind(f);
    QUIET.with(|q| q.set(was));
    r.map_err(|p| {
        let msg = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        msg.lines().next().unwrap_or("").escape_debug().to_string()
    })
}

/// Prints a line on stdout, ignoring errors: a closed pipe (`fdemtm run CASE | head -1`) must
/// not stop a run before it has written its files (`println!` panics on it).
pub fn print_line(s: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{s}");
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_panic_becomes_its_message() {
        let r: Result<(), String> = super::catch_quietly(|| panic!("bad {}\nsecond line", 1));
        assert_eq!(r, Err("bad 1".to_string()));
        assert_eq!(super::catch_quietly(|| 3), Ok(3));
    }
}
