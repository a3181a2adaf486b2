#![cfg(feature = "cli")]
//! `--help` and docs/cli.md in step: for every subcommand `umbra --help` lists, the flags of
//! `umbra SUB --help` and their `[default: …]` must be those of the table under
//! `### umbra SUB options` in docs/cli.md, row for row, so neither can drift from the other.
//! Both sides are read as they are (the real binary's help, the real file); nothing of either is
//! copied here. Also: no flag's help may call a value "the default" other than its
//! `[default: …]`.
//!
//! The table's format (docs/cli.md, "Options of each command"):
//!
//! ```text
//! ### umbra SUB options
//!
//! | flag | default | meaning |
//! |---|---|---|
//! | `SCENE` | — | a positional argument: no `--`, not compared |
//! | `--count N` | `32` | … |
//! | `-q`, `--quiet` | — | … |
//! ```
//!
//! The default cell holds clap's `[default: …]` value exactly (backticks aside), or `—` where
//! `--help` shows none.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_umbra");

/// The doc file, found from the crate's root (not the working directory of the test run).
const DOCS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/cli.md");

/// What the default cell holds for a flag without a default.
const NO_DEFAULT: &str = "—";

// ---------------------------------------------------------------------------------------------
// The help side

/// `umbra ARGS…` (a `--help` call): its stdout, or a panic with the command and its stderr.
fn help_text(args: &[&str]) -> String {
    let out = Command::new(BIN)
        .args(args)
        // Help parsed as plain text: no colour codes even where the caller's environment asks for them.
        .env("NO_COLOR", "1")
        .env_remove("CLICOLOR_FORCE")
        .output()
        .unwrap_or_else(|e| panic!("could not run {BIN} {}: {e}", args.join(" ")));
    assert!(
        out.status.success(),
        "umbra {} exited with {}: {}",
        args.join(" "),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap_or_else(|e| panic!("umbra {}: the help is not UTF-8: {e}", args.join(" ")))
}

/// The visible subcommands, in the order of `umbra --help`'s "Commands:" section (hidden ones
/// such as `make-demo` are not listed there). clap's own `help` pseudo-command is left out: it
/// has no flags of its own and is not umbra's.
fn subcommands(top_help: &str) -> Vec<String> {
    let mut names = Vec::new();
    let mut in_commands = false;
    for line in top_help.lines() {
        if is_heading(line) {
            in_commands = line.trim_end() == "Commands:";
            continue;
        }
        if in_commands {
            if let Some(name) = line.split_whitespace().next() {
                if name != "help" {
                    names.push(name.to_string());
                }
            }
        }
    }
    names
}

/// A section heading of clap's help ("Options:", "Arguments:", "Commands:", or a custom
/// `help_heading`): unindented and ending in a colon.
fn is_heading(line: &str) -> bool {
    !line.starts_with(char::is_whitespace) && line.trim_end().ends_with(':') && !line.trim().is_empty()
}

/// One long flag as `--help` shows it.
#[derive(Debug, Clone, PartialEq)]
struct HelpFlag {
    /// `--name`.
    name: String,
    /// The value of clap's `[default: …]`, if it shows one.
    default: Option<String>,
    /// The help text with the `[default: …]` and `[possible values: …]` brackets and the
    /// "Possible values:" list taken out, whitespace collapsed.
    prose: String,
    /// The "Possible values:" list of the long help: each value and its description ("" where
    /// it has none).
    values: Vec<(String, String)>,
}

/// Collapses every run of whitespace (line breaks of wrapped help included) into one space.
fn collapse(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The first `[KEY: …]` bracket in `text`: its value and `text` without it. Brackets inside the
/// value (a default such as `[0, 1]`) are matched, so the value ends at its own `]`.
fn take_bracket(text: &str, key: &str) -> Result<Option<(String, String)>, String> {
    let open = format!("[{key}: ");
    let Some(start) = text.find(&open) else { return Ok(None) };
    let mut depth = 0usize;
    for (i, c) in text[start..].char_indices() {
        match c {
            '[' => depth += 1,
            ']' => {
                depth -= 1;
                if depth == 0 {
                    let end = start + i;
                    let value = text[start + open.len()..end].trim().to_string();
                    let rest = format!("{} {}", &text[..start], &text[end + 1..]);
                    return Ok(Some((value, rest)));
                }
            }
            _ => {}
        }
    }
    Err(format!("an unclosed {open}…] in {text:?}"))
}

/// The long flags of one `--help` text, in its order. clap writes each option as a line indented
/// by 2 (`  -q, --quiet`) or 6 (`      --json <JSON>`) spaces, its help either on the same line
/// after two or more spaces (short format) or on the lines below, indented further (long format,
/// with blank lines between the entries and a "Possible values:" list for value enums).
fn parse_help(text: &str) -> Result<Vec<HelpFlag>, String> {
    // (name, lines of its help) per entry.
    let mut entries: Vec<(String, Vec<String>)> = Vec::new();
    let mut in_entry = false;
    for line in text.lines() {
        if is_heading(line) {
            in_entry = false;
            continue;
        }
        let indent = line.len() - line.trim_start().len();
        let trimmed = line.trim();
        if (1..=6).contains(&indent) && trimmed.starts_with('-') {
            // The flag part ends at the first run of two spaces (value names hold single spaces
            // at most, as `<FX,FY TX,TY SX,SY>`).
            let (flags, rest) = trimmed.split_once("  ").unwrap_or((trimmed, ""));
            let long = flags
                .split([' ', ','])
                .find(|t| t.starts_with("--"))
                .map(|t| t.split(['=', '<', '[']).next().unwrap_or(t).to_string());
            match long {
                Some(name) => {
                    entries.push((name, vec![rest.trim().to_string()]));
                    in_entry = true;
                }
                // A short-only flag: not in the tables (they list long flags).
                None => in_entry = false,
            }
        } else if in_entry {
            if let Some((_, lines)) = entries.last_mut() {
                lines.push(line.to_string());
            }
        }
    }
    entries.into_iter().map(|(name, lines)| help_flag(name, &lines)).collect()
}

/// One entry's help lines as a flag: its default, possible values and prose.
fn help_flag(name: String, lines: &[String]) -> Result<HelpFlag, String> {
    // The long help's "Possible values:" list: "- NAME: description" or "- NAME" lines, up to
    // the next blank line; a description that wraps continues on lines without the dash.
    let mut values: Vec<(String, String)> = Vec::new();
    let mut rest: Vec<&str> = Vec::new();
    let mut in_values = false;
    for line in lines {
        let t = line.trim();
        if t == "Possible values:" {
            in_values = true;
        } else if in_values && t.is_empty() {
            in_values = false;
        } else if in_values {
            if let Some(entry) = t.strip_prefix("- ") {
                let (value, description) = entry.split_once(':').unwrap_or((entry, ""));
                values.push((value.trim().to_string(), description.trim().to_string()));
            } else if let Some((_, description)) = values.last_mut() {
                description.push(' ');
                description.push_str(t);
            }
        } else {
            rest.push(t);
        }
    }
    let mut prose = collapse(&rest.join(" "));
    let mut default = None;
    if let Some((value, without)) = take_bracket(&prose, "default").map_err(|e| format!("{name}: {e}"))? {
        default = Some(value);
        prose = collapse(&without);
    }
    if take_bracket(&prose, "default").map_err(|e| format!("{name}: {e}"))?.is_some() {
        return Err(format!("{name}: its help shows two [default: …] brackets"));
    }
    // The short format's "[possible values: a, b]" (no descriptions) goes out of the prose, so
    // a value named "default" (--preset's) is not read as a word of the text.
    if let Some((_, without)) = take_bracket(&prose, "possible values").map_err(|e| format!("{name}: {e}"))? {
        prose = collapse(&without);
    }
    Ok(HelpFlag { name, default, prose, values })
}

// ---------------------------------------------------------------------------------------------
// The docs side

/// One row of a doc table that names a long flag.
#[derive(Debug, Clone, PartialEq)]
struct DocRow {
    /// `--name`.
    flag: String,
    /// The default cell, `None` for `—`.
    default: Option<String>,
    /// The line of docs/cli.md (from 1), for the messages.
    line: usize,
}

/// The cells of a table row, split at the pipes that are not escaped (`\|`).
fn cells(line: &str) -> Vec<String> {
    let mut cells = Vec::new();
    let mut cell = String::new();
    let mut chars = line.trim().chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                cell.push('|');
                chars.next();
            }
            '|' => cells.push(std::mem::take(&mut cell)),
            _ => cell.push(c),
        }
    }
    cells.push(cell);
    // `| a | b |` splits into "", " a ", " b ", "": the outer pipes' empty ends go.
    if cells.first().is_some_and(|c| c.trim().is_empty()) {
        cells.remove(0);
    }
    if cells.last().is_some_and(|c| c.trim().is_empty()) {
        cells.pop();
    }
    cells.into_iter().map(|c| c.trim().to_string()).collect()
}

/// The options tables of docs/cli.md by subcommand: every `### umbra SUB options` heading
/// outside code blocks, followed by its `| flag | default | meaning |` table.
fn parse_docs(text: &str) -> Result<BTreeMap<String, Vec<DocRow>>, String> {
    let lines: Vec<&str> = text.lines().collect();
    let mut tables = BTreeMap::new();
    let mut in_code = false;
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i].trim();
        i += 1;
        if line.starts_with("```") {
            in_code = !in_code;
            continue;
        }
        let Some(title) = line.strip_prefix("### ").filter(|_| !in_code) else { continue };
        let title = title.replace('`', "");
        let Some(sub) = title.strip_prefix("umbra ").and_then(|t| t.strip_suffix(" options")) else { continue };
        let heading_line = i;
        while i < lines.len() && lines[i].trim().is_empty() {
            i += 1;
        }
        let mut table: Vec<(usize, &str)> = Vec::new();
        while i < lines.len() && lines[i].trim_start().starts_with('|') {
            table.push((i + 1, lines[i]));
            i += 1;
        }
        let [(header_line, header), (_, rule), rows @ ..] = table.as_slice() else {
            return Err(format!(
                "docs/cli.md line {heading_line}: `### umbra {sub} options` is not followed by a table"
            ));
        };
        let header: Vec<String> = cells(header).iter().map(|c| c.to_lowercase()).collect();
        let column = |name: &str| {
            header.iter().position(|c| c == name).ok_or_else(|| {
                format!("docs/cli.md line {header_line}: the table of umbra {sub} has no {name:?} column")
            })
        };
        let (flag_col, default_col) = (column("flag")?, column("default")?);
        if !cells(rule).iter().all(|c| c.chars().all(|c| matches!(c, '-' | ':'))) {
            return Err(format!("docs/cli.md: the table of umbra {sub} lacks its |---| line under the header"));
        }
        let mut parsed = Vec::new();
        for &(line, row) in rows {
            let cells = cells(row);
            let cell = |col: usize| {
                cells
                    .get(col)
                    .ok_or_else(|| format!("docs/cli.md line {line}: the row has {} cells, too few", cells.len()))
            };
            let flag_cell = cell(flag_col)?.replace('`', "");
            let longs: Vec<String> = flag_cell
                .split([' ', ','])
                .filter(|t| t.starts_with("--"))
                .map(|t| t.split(['=', '[']).next().unwrap_or(t).to_string())
                .collect();
            let flag = match longs.as_slice() {
                [] => continue, // a positional argument
                [one] => one.clone(),
                _ => return Err(format!("docs/cli.md line {line}: one long flag per row, not {}", longs.join(", "))),
            };
            let default = match cell(default_col)?.replace('`', "").trim() {
                "" => {
                    return Err(format!(
                        "docs/cli.md line {line}: {flag}'s default cell is empty (write {NO_DEFAULT} for none)"
                    ))
                }
                NO_DEFAULT => None,
                value => Some(value.to_string()),
            };
            parsed.push(DocRow { flag, default, line });
        }
        if tables.insert(sub.to_string(), parsed).is_some() {
            return Err(format!("docs/cli.md line {heading_line}: a second `### umbra {sub} options` table"));
        }
    }
    Ok(tables)
}

// ---------------------------------------------------------------------------------------------
// The comparison

/// Where `umbra SUB --help`'s flags and the doc table for SUB disagree, one message each, naming
/// the flag and the side that is wrong.
fn disagreements(sub: &str, help: &[HelpFlag], rows: &[DocRow]) -> Vec<String> {
    let mut problems = Vec::new();
    let mut seen = BTreeSet::new();
    for row in rows {
        if !seen.insert(row.flag.as_str()) {
            problems.push(format!("umbra {sub} {}: docs/cli.md line {}: a second row for it", row.flag, row.line));
        }
    }
    for flag in help {
        // Every command has --help; the docs say so once instead of a row per table.
        if flag.name == "--help" {
            continue;
        }
        match rows.iter().find(|r| r.flag == flag.name) {
            None => problems.push(format!(
                "umbra {sub} {}: in `umbra {sub} --help` but not in docs/cli.md's `### umbra {sub} options` table: \
                 the docs are missing its row",
                flag.name
            )),
            Some(row) if row.default != flag.default => problems.push(format!(
                "umbra {sub} {}: --help shows {} but docs/cli.md line {} says {}: the doc row is wrong \
                 (the code's default is the interface; change the help text only if it is the help that lies)",
                flag.name,
                flag.default.as_ref().map_or("no default".to_string(), |d| format!("[default: {d}]")),
                row.line,
                row.default.as_ref().map_or(format!("{NO_DEFAULT} (none)"), |d| format!("`{d}`")),
            )),
            Some(_) => {}
        }
    }
    for row in rows {
        if !help.iter().any(|f| f.name == row.flag) {
            problems.push(format!(
                "umbra {sub} {}: docs/cli.md line {} documents it but `umbra {sub} --help` has no such flag: \
                 the doc row is stale (or the flag was renamed)",
                row.flag, row.line
            ));
        }
    }
    problems
}

/// Where a flag with a `[default: D]` has help that calls another value the default: a
/// possible value described as "the default", a `"VALUE" (…, the default)` in the prose, or a
/// `(default X)` / `default: X` in the prose. Words that are no value (`default: the scene's
/// method`) are not read as one.
fn contradictions(sub: &str, flag: &HelpFlag) -> Vec<String> {
    let Some(default) = &flag.default else { return Vec::new() };
    let default = default.trim_matches('"');
    let mut problems = Vec::new();
    let mut wrong = |what: String| {
        problems.push(format!(
            "umbra {sub} {}: --help shows [default: {default}] but {what}: the help text is wrong",
            flag.name
        ))
    };
    for (value, description) in &flag.values {
        if description.to_lowercase().contains("the default") && value != default {
            wrong(format!("its possible value {value:?} is described as the default ({description:?})"));
        }
    }
    let prose = &flag.prose;
    let lower = prose.to_lowercase();
    for (at, _) in lower.match_indices("the default") {
        // The value the phrase speaks of: the last quoted word before it in its sentence.
        let sentence_start = lower[..at].rfind(['.', ';']).map_or(0, |i| i + 1);
        let before = &prose[sentence_start..at];
        let quoted: Vec<&str> = before.split('"').collect();
        if quoted.len() >= 3 {
            let value = quoted[quoted.len() - 2];
            if value != default {
                wrong(format!("its text calls \"{value}\" the default ({prose:?})"));
            }
        }
    }
    for (at, word) in lower.match_indices("default") {
        let after = &prose[at + word.len()..];
        let (colon, paren) = (after.starts_with(':'), lower[..at].ends_with('('));
        if !(colon || paren) {
            continue;
        }
        let value = after
            .trim_start_matches(':')
            .split_whitespace()
            .next()
            .unwrap_or("")
            .trim_matches(|c: char| matches!(c, '"' | '\'' | '`' | '.' | ',' | ';' | ')'));
        let not_a_value = value.is_empty() || ["the", "a", "an", "as", "is"].contains(&value.to_lowercase().as_str());
        if !not_a_value && value != default {
            wrong(format!("its text says the default is {value:?} ({prose:?})"));
        }
    }
    problems
}

/// Every visible subcommand's help, parsed: (name, flags).
fn all_help() -> Vec<(String, Vec<HelpFlag>)> {
    let subs = subcommands(&help_text(&["--help"]));
    // A sanity check of the parsing itself: the oldest commands must be found.
    for known in ["estimate", "eval", "synth"] {
        assert!(
            subs.iter().any(|s| s == known),
            "`umbra --help`'s Commands: section read as {subs:?}, without {known}"
        );
    }
    subs.into_iter()
        .map(|sub| {
            let text = help_text(&[&sub, "--help"]);
            let flags = parse_help(&text).unwrap_or_else(|e| panic!("umbra {sub} --help: {e}\n{text}"));
            (sub, flags)
        })
        .collect()
}

#[test]
fn every_subcommand_help_matches_its_docs_table() {
    let text = std::fs::read_to_string(DOCS).unwrap_or_else(|e| panic!("reading {}: {e}", Path::new(DOCS).display()));
    let tables = parse_docs(&text).unwrap_or_else(|e| panic!("{e}"));
    let help = all_help();
    let mut problems = Vec::new();
    for (sub, flags) in &help {
        match tables.get(sub) {
            None => problems.push(format!(
                "umbra {sub}: docs/cli.md has no `### umbra {sub} options` table: add one with a row per flag of \
                 `umbra {sub} --help`"
            )),
            Some(rows) => problems.extend(disagreements(sub, flags, rows)),
        }
    }
    for sub in tables.keys() {
        if !help.iter().any(|(s, _)| s == sub) {
            problems.push(format!(
                "docs/cli.md has a `### umbra {sub} options` table but `umbra --help` lists no {sub}: the docs are stale"
            ));
        }
    }
    assert!(problems.is_empty(), "--help and docs/cli.md disagree:\n  {}", problems.join("\n  "));
}

#[test]
fn no_help_calls_another_value_the_default() {
    let problems: Vec<String> =
        all_help().iter().flat_map(|(sub, flags)| flags.iter().flat_map(|f| contradictions(sub, f))).collect();
    assert!(problems.is_empty(), "help texts contradict their own defaults:\n  {}", problems.join("\n  "));
}

// ---------------------------------------------------------------------------------------------
// The parsers on small made-up texts, so a change of clap's layout shows as a failure here
// rather than as a comparison that quietly finds no flags.

#[test]
fn the_help_parser_reads_both_layouts_and_wrapped_brackets() {
    let short = "About\n\nUsage: umbra x [OPTIONS]\n\nArguments:\n  <SCENE>  The scene\n\nOptions:\n      \
                 --count <COUNT>    Number of scenes [default: 32]\n  -q, --quiet        Quiet\n      \
                 --edge <FX,FY TX,TY>  An edge\n      --preset <P>  A preset [possible values: fast, default]\n  \
                 -h, --help         Print help\n";
    let flags = parse_help(short).expect("parses");
    let names: Vec<&str> = flags.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["--count", "--quiet", "--edge", "--preset", "--help"]);
    assert_eq!(flags[0].default.as_deref(), Some("32"));
    assert_eq!(flags[0].prose, "Number of scenes");
    assert_eq!(flags[1].default, None);
    assert_eq!(flags[3].prose, "A preset", "the possible values are out of the prose");

    let long = "Options:\n      --method <METHOD>\n          The method: \"thesis\" or \"umbra\"\n\n          \
                Possible values:\n          - umbra:  umbra's own. The default\n          - thesis\n          \n          \
                [default:\n          thesis]\n\n      --mn <R>\n          Resolutions [default: 17x65,33x129]; more\n";
    let flags = parse_help(long).expect("parses");
    assert_eq!(flags.len(), 2);
    assert_eq!(flags[0].default.as_deref(), Some("thesis"), "a [default: …] wrapped over two lines");
    assert_eq!(
        flags[0].values,
        [("umbra".into(), "umbra's own. The default".into()), ("thesis".into(), String::new())]
    );
    assert_eq!(flags[0].prose, "The method: \"thesis\" or \"umbra\"");
    assert_eq!(flags[1].default.as_deref(), Some("17x65,33x129"));
    assert_eq!(flags[1].prose, "Resolutions ; more");
    assert!(subcommands("Commands:\n  app  The app\n  help  Print help\n\nOptions:\n  -h\n") == ["app"]);
}

#[test]
fn the_docs_parser_reads_the_tables_and_skips_code_and_positionals() {
    let doc =
        "```\n### umbra fake options\n```\n\n### umbra x options\n\n| flag | default | meaning |\n|---|---|---|\n\
               | `SCENE` | — | a positional |\n| `--count N` | `32` | a \\| b |\n| `-q`, `--quiet` | — | quiet |\n\n\
               ### umbra y options\n\n| flag | default | meaning |\n|:--|--|--|\n";
    let tables = parse_docs(doc).expect("parses");
    assert_eq!(tables.keys().collect::<Vec<_>>(), ["x", "y"], "the heading in the code block is no table");
    let x = &tables["x"];
    assert_eq!(x.len(), 2);
    assert_eq!((x[0].flag.as_str(), x[0].default.as_deref(), x[0].line), ("--count", Some("32"), 10));
    assert_eq!((x[1].flag.as_str(), x[1].default.as_deref()), ("--quiet", None));
    assert!(tables["y"].is_empty());
    assert!(parse_docs("### umbra z options\n\nno table\n").is_err());
    assert!(parse_docs("### umbra z options\n\n| flag | meaning |\n|---|---|\n").is_err(), "no default column");
}

#[test]
fn the_comparison_names_the_flag_and_the_wrong_side() {
    let flag = |name: &str, default: Option<&str>, prose: &str| HelpFlag {
        name: name.into(),
        default: default.map(Into::into),
        prose: prose.into(),
        values: Vec::new(),
    };
    let row =
        |flag: &str, default: Option<&str>, line| DocRow { flag: flag.into(), default: default.map(Into::into), line };
    let help = [flag("--count", Some("32"), ""), flag("--new", None, ""), flag("--help", None, "")];
    let rows = [row("--count", Some("33"), 5), row("--gone", None, 6)];
    let problems = disagreements("x", &help, &rows);
    assert_eq!(problems.len(), 3, "{problems:#?}");
    assert!(
        problems[0].contains("--count")
            && problems[0].contains("[default: 32]")
            && problems[0].contains("doc row is wrong")
    );
    assert!(problems[1].contains("--new") && problems[1].contains("docs are missing"));
    assert!(problems[2].contains("--gone") && problems[2].contains("stale"));

    let mut method = flag("--method", Some("thesis"), "The method: \"umbra\" (the default) or \"thesis\"");
    method.values = vec![("umbra".into(), "umbra's own. The default".into()), ("thesis".into(), String::new())];
    assert_eq!(contradictions("x", &method).len(), 2, "{:#?}", contradictions("x", &method));
    assert_eq!(contradictions("x", &flag("--r", Some("4"), "Samplings (default 3)")).len(), 1);
    // Agreeing texts, and words after "default" that are no value, raise nothing.
    for ok in [
        flag("--method", Some("umbra"), "The method: \"umbra\" (umbra's own, the default) or \"thesis\""),
        flag("--photos", Some("none"), "Variants. Default: none"),
        flag("--method", Some("umbra"), "default: the scene's method, else umbra"),
        flag("--x", None, "Anything (default 3)"),
    ] {
        assert!(contradictions("x", &ok).is_empty(), "{:?}", contradictions("x", &ok));
    }
}
