//! SIGKILL at up to 20 instants of the writing of each file kind of a sweep cell (and of the
//! sweep's report), each followed by a resume (scripts/kill-check.sh, which injects the kills
//! with strace): every resumed sweep is byte-identical to one never killed. Without strace the
//! script says SKIP and this test reports the skip.

mod common;

#[test]
fn a_sweep_killed_while_writing_any_file_resumes_to_the_same_bytes() {
    let Some(table) = common::check_script("kill-check.sh") else { return };
    // One row per file kind, each with kills that all resumed to the same bytes.
    let rows: Vec<Vec<&str>> = table.lines().skip(2).map(|l| l.split('|').map(str::trim).collect()).collect();
    assert_eq!(rows.len(), 8, "{table}");
    for row in rows {
        let kills: usize = row[3].parse().unwrap();
        assert!(kills > 0 && row[4] == row[3] && row[5] == "0" && row[6] == "0", "{table}");
    }
}
