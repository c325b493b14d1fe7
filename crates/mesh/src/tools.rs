//! External tools that tests and examples use when the machine has them
//! (gmsh, python with meshio, CalculiX `ccx`), and the one policy for their
//! absence.
//!
//! A test that needs a tool calls [`not_run`] when the tool is missing:
//! 1. on a developer's machine it prints `NOTICE: <test> NOT RUN: <why>` and
//!    the test returns (a missing optional tool is reported, never silently
//!    skipped);
//! 2. with `DENSIFY_REQUIRE_TOOLS=1` in the environment (set by `.ci/run`,
//!    which installs every tool) it panics with the same text, so a CI
//!    machine without the tool fails instead of passing a test that did not
//!    run.

/// The environment variable that turns a missing tool into a failure.
pub const REQUIRE_TOOLS: &str = "DENSIFY_REQUIRE_TOOLS";

/// Whether [`REQUIRE_TOOLS`] is set to anything but empty or `0`.
pub fn tools_required() -> bool {
    std::env::var(REQUIRE_TOOLS).is_ok_and(|v| !v.is_empty() && v != "0")
}

/// Report that `test` did not run because of `why` (module docs, steps 1–2).
///
/// # Panics
/// When [`tools_required`]: the missing tool is then an error of the machine.
pub fn not_run(test: &str, why: &str) {
    let line = format!("NOTICE: {test} NOT RUN: {why}");
    if tools_required() {
        panic!("{line} ({REQUIRE_TOOLS} is set: every tool must be installed)");
    }
    println!("{line}");
}

#[cfg(test)]
mod tests {
    use super::*;

    // One test touches the variable, so no other test sees it change.
    #[test]
    fn a_missing_tool_is_a_notice_unless_tools_are_required() {
        let before = std::env::var(REQUIRE_TOOLS).ok();
        std::env::set_var(REQUIRE_TOOLS, "0");
        assert!(!tools_required());
        not_run("t", "no tool");
        std::env::set_var(REQUIRE_TOOLS, "1");
        assert!(tools_required());
        let r = std::panic::catch_unwind(|| not_run("t", "no tool"));
        let msg = r.expect_err("panics when tools are required");
        let text = msg.downcast_ref::<String>().cloned().unwrap_or_default();
        assert!(text.contains("t NOT RUN: no tool"), "{text}");
        match before {
            Some(v) => std::env::set_var(REQUIRE_TOOLS, v),
            None => std::env::remove_var(REQUIRE_TOOLS),
        }
    }
}
