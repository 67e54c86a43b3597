//! Tidy tests (as rust-analyzer's): properties of the source tree itself
//! that no compiler checks. Function bodies stay short enough to hold in
//! mind, every documentation link resolves, and `ARCHITECTURE.md` names
//! every crate and top-level folder that exists.

use std::path::{Path, PathBuf};

/// The longest function body, lines (from the line of its `{` to the line
/// of its `}`), outside [`LONG_FUNCTIONS`].
const MAX_BODY_LINES: usize = 150;

/// Function bodies allowed over [`MAX_BODY_LINES`]: (file, function name,
/// why). Empty since issue 20 split the last ones; an entry whose function
/// has become short fails the test, so the list can only shrink.
const LONG_FUNCTIONS: &[(&str, &str, &str)] = &[];

/// A function whose body is too long: file (relative to the root), name,
/// 1-based line of `fn`, body lines.
#[derive(Debug, Clone, PartialEq)]
struct LongFn {
    file: String,
    name: String,
    line: usize,
    lines: usize,
}

/// Rust source with comments, string and character literals blanked out
/// (replaced by spaces, line breaks kept), so that braces and `fn` in them
/// do not count. Lifetimes (`'a`) are kept.
fn code_only(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    // Blank `b[from..to]`, keeping line breaks.
    let blank = |out: &mut Vec<u8>, from: usize, to: usize| {
        out.extend(
            b[from..to]
                .iter()
                .map(|&c| if c == b'\n' { c } else { b' ' }),
        );
    };
    while i < b.len() {
        let rest = &b[i..];
        if rest.starts_with(b"//") {
            let end = rest
                .iter()
                .position(|&c| c == b'\n')
                .map_or(b.len(), |n| i + n);
            blank(&mut out, i, end);
            i = end;
        } else if rest.starts_with(b"/*") {
            let (mut depth, mut j) = (0usize, i);
            while j < b.len() {
                if b[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if b[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    j += 1;
                }
            }
            blank(&mut out, i, j);
            i = j;
        } else if let Some(hashes) = raw_string_start(rest) {
            // r"..." or r#"..."# (and br...): ends at `"` and as many `#`.
            let open = i + rest.iter().position(|&c| c == b'"').unwrap_or(0) + 1;
            let close: Vec<u8> = std::iter::once(b'"')
                .chain(std::iter::repeat_n(b'#', hashes))
                .collect();
            let end = b[open..]
                .windows(close.len())
                .position(|w| w == close.as_slice())
                .map_or(b.len(), |n| open + n + close.len());
            blank(&mut out, i, end);
            i = end;
        } else if b[i] == b'"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            let end = (j + 1).min(b.len());
            blank(&mut out, i, end);
            i = end;
        } else if b[i] == b'\'' {
            // A character literal: 'x', '\n', '\u{..}', '{'; else a lifetime.
            let len = if rest.get(1) == Some(&b'\\') {
                rest.iter().skip(2).position(|&c| c == b'\'').map(|n| n + 3)
            } else {
                let c = std::str::from_utf8(&rest[1..rest.len().min(5)])
                    .ok()
                    .or_else(|| std::str::from_utf8(&rest[1..rest.len().min(2)]).ok())
                    .and_then(|s| s.chars().next());
                c.and_then(|c| {
                    let n = 1 + c.len_utf8();
                    (rest.get(n) == Some(&b'\'')).then_some(n + 1)
                })
            };
            match len {
                Some(n) => {
                    blank(&mut out, i, i + n);
                    i += n;
                }
                None => {
                    out.push(b[i]);
                    i += 1;
                }
            }
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The number of `#` of a raw string starting here (`r"`, `r#"`, `br"`),
/// `None` if none starts here.
fn raw_string_start(rest: &[u8]) -> Option<usize> {
    let r = rest
        .strip_prefix(b"br")
        .or_else(|| rest.strip_prefix(b"r"))?;
    let hashes = r.iter().take_while(|&&c| c == b'#').count();
    (r.get(hashes) == Some(&b'"')).then_some(hashes)
}

/// Whether `b[i]` starts an identifier that is not the tail of another.
fn word_start(b: &[u8], i: usize) -> bool {
    i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')
}

/// Every function of `src` whose body is longer than `max` lines.
fn long_functions(file: &str, src: &str, max: usize) -> Vec<LongFn> {
    let code = code_only(src);
    let b = code.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(n) = code[i..].find("fn ") {
        let at = i + n;
        i = at + 3;
        if !word_start(b, at) {
            continue;
        }
        let name: String = code[i..]
            .trim_start()
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            continue;
        }
        // The body opens at the first `{` outside parentheses and brackets;
        // a `;` first is a declaration without one.
        let (mut depth, mut j, mut open) = (0i32, i, None);
        while j < b.len() {
            match b[j] {
                b'(' | b'[' => depth += 1,
                b')' | b']' => depth -= 1,
                b';' if depth <= 0 => break,
                b'{' if depth <= 0 => {
                    open = Some(j);
                    break;
                }
                _ => {}
            }
            j += 1;
        }
        let Some(open) = open else { continue };
        let (mut depth, mut close) = (0usize, b.len() - 1);
        for (k, &c) in b.iter().enumerate().skip(open) {
            match c {
                b'{' => depth += 1,
                b'}' => {
                    depth -= 1;
                    if depth == 0 {
                        close = k;
                        break;
                    }
                }
                _ => {}
            }
        }
        let lines = code[open..=close].matches('\n').count() + 1;
        if lines > max {
            out.push(LongFn {
                file: file.to_string(),
                name,
                line: code[..at].matches('\n').count() + 1,
                lines,
            });
        }
    }
    out
}

/// Comment blocks of `src` that quote a validation run: they name one of
/// the validation cruises and hold a number with a unit (`cm/s`, `m/s`,
/// `degrees`). Such numbers go stale in code; they belong in
/// `docs/validation.md`, which the code may point to. Returns each block's
/// first line number and text.
fn lab_notes(src: &str) -> Vec<(usize, String)> {
    const CRUISES: [&str; 6] = [
        "`big`",
        "big cruise",
        "north-atlantic",
        "example cruise",
        "noise draws",
        "noise seed",
    ];
    const UNITS: [&str; 4] = [" cm/s", " m/s", " degrees", " deg "];
    let quotes = |block: &str| {
        CRUISES.iter().any(|c| block.contains(c))
            && UNITS.iter().any(|u| {
                block.match_indices(u).any(|(i, _)| {
                    block[..i]
                        .chars()
                        .next_back()
                        .is_some_and(|c| c.is_ascii_digit())
                })
            })
    };
    let mut out = Vec::new();
    let mut block: Option<(usize, String)> = None;
    for (i, line) in src.lines().enumerate() {
        match line.trim_start().strip_prefix("//") {
            Some(text) => {
                let b = block.get_or_insert_with(|| (i + 1, String::new()));
                b.1.push(' ');
                b.1.push_str(text.trim_start_matches(['/', '!']).trim());
            }
            None => {
                if let Some(b) = block.take().filter(|b| quotes(&b.1)) {
                    out.push(b);
                }
            }
        }
    }
    out.extend(block.filter(|b| quotes(&b.1)));
    out
}

/// The workspace root.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask sits in the workspace root")
        .to_path_buf()
}

/// Every `.rs` file under `dir`, sorted.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The folders of the workspace's crates (`crates/*`), sorted.
fn crate_dirs(root: &Path) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root.join("crates"))
        .expect("crates/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("Cargo.toml").is_file())
        .collect();
    dirs.sort();
    dirs
}

/// The `[text](target)` link targets of a Markdown text, outside code
/// spans and fenced blocks.
fn markdown_links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        // Drop code spans: every other piece between backticks.
        let prose: String = line
            .split('`')
            .enumerate()
            .filter(|(k, _)| k % 2 == 0)
            .map(|(_, s)| s)
            .collect::<Vec<_>>()
            .join(" ");
        let mut rest = prose.as_str();
        while let Some(k) = rest.find("](") {
            let after = &rest[k + 2..];
            let Some(end) = after.find(')') else { break };
            out.push(after[..end].trim().to_string());
            rest = &after[end..];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scanner_counts_bodies_not_comments_or_strings() {
        let src = "fn a() {\n    let s = \"}}}\"; // }\n    let c = '{';\n}\n\
                   fn b<T: Fn() -> u8>(x: [u8; 2]) -> u8 where T: Copy {\n\n\n\n}\n\
                   trait T { fn c(&self); }\n\
                   fn d() { let r = r#\"{\"#; /* { */ }\n";
        let all = long_functions("x.rs", src, 0);
        let got: Vec<(&str, usize, usize)> = all
            .iter()
            .map(|f| (f.name.as_str(), f.line, f.lines))
            .collect();
        // `c` has no body; `d`'s braces in its raw string and comment are not
        // counted, nor `a`'s in its string, comment and character literal.
        assert_eq!(got, [("a", 1, 4), ("b", 5, 5), ("d", 11, 1)]);
        assert!(long_functions("x.rs", src, 4).iter().all(|f| f.name == "b"));
    }

    /// No function body in `crates/*/src` or `xtask/src` is longer than
    /// [`MAX_BODY_LINES`], but those of [`LONG_FUNCTIONS`]; and each of
    /// those still is (the list only shrinks).
    #[test]
    fn function_bodies_are_short() {
        let root = root();
        let mut files = Vec::new();
        for dir in crate_dirs(&root) {
            rust_files(&dir.join("src"), &mut files);
        }
        rust_files(&root.join("xtask/src"), &mut files);
        let mut long = Vec::new();
        for path in &files {
            let rel = path
                .strip_prefix(&root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            let src = std::fs::read_to_string(path).unwrap();
            long.extend(long_functions(&rel, &src, MAX_BODY_LINES));
        }
        let allowed = |f: &LongFn| {
            LONG_FUNCTIONS
                .iter()
                .any(|(p, n, _)| *p == f.file && *n == f.name)
        };
        let unexpected: Vec<String> = long
            .iter()
            .filter(|f| !allowed(f))
            .map(|f| {
                format!(
                    "{}:{} fn {} has a body of {} lines",
                    f.file, f.line, f.name, f.lines
                )
            })
            .collect();
        assert!(
            unexpected.is_empty(),
            "function bodies over {MAX_BODY_LINES} lines (split them):\n{}",
            unexpected.join("\n")
        );
        let stale: Vec<String> = LONG_FUNCTIONS
            .iter()
            .filter(|(p, n, _)| !long.iter().any(|f| f.file == *p && f.name == *n))
            .map(|(p, n, _)| format!("{p} fn {n}"))
            .collect();
        assert!(
            stale.is_empty(),
            "no longer over {MAX_BODY_LINES} lines: remove from LONG_FUNCTIONS:\n{}",
            stale.join("\n")
        );
    }

    /// A comment that quotes a validation run is found; one that points to
    /// `docs/validation.md` without numbers, or gives a number without a
    /// cruise, is not.
    #[test]
    fn lab_notes_are_found() {
        let src = "/// Default 0.02 (`big` cruise:\n/// 17 cm/s off in a gap).\nfn a() {}\n\
                   // Counting cells as independent misses it (docs/validation.md).\n\
                   // A heading error of 2 degrees makes 1 cm/s.\nfn b() {}\n";
        let notes = lab_notes(src);
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert_eq!(notes[0].0, 1);
    }

    /// No code comment in `crates/*/src` or `xtask/src` quotes a validation
    /// run ([`lab_notes`]): the numbers live in `docs/validation.md`.
    #[test]
    fn no_validation_numbers_in_code_comments() {
        let root = root();
        let mut files = Vec::new();
        for dir in crate_dirs(&root) {
            rust_files(&dir.join("src"), &mut files);
        }
        rust_files(&root.join("xtask/src"), &mut files);
        let found: Vec<String> = files
            .iter()
            .flat_map(|path| {
                let src = std::fs::read_to_string(path).unwrap();
                let rel = path.strip_prefix(&root).unwrap().display().to_string();
                lab_notes(&src)
                    .into_iter()
                    .map(move |(line, text)| format!("{rel}:{line}:{text}"))
            })
            .collect();
        assert!(
            found.is_empty(),
            "validation numbers in code comments (move them to docs/validation.md):\n{}",
            found.join("\n")
        );
    }

    #[test]
    fn markdown_links_skip_code() {
        let text = "see [a](docs/a.md#x) and `[b](no.md)`\n```\n[c](no.md)\n```\n[d](https://x)";
        assert_eq!(markdown_links(text), ["docs/a.md#x", "https://x"]);
    }

    /// Every relative link of `docs/*.md`, `README.md` and `ARCHITECTURE.md`
    /// names a file or folder that exists (anchors are not checked).
    #[test]
    fn every_doc_link_resolves() {
        let root = root();
        let mut docs = vec![root.join("README.md"), root.join("ARCHITECTURE.md")];
        let mut in_docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "md"))
            .collect();
        in_docs.sort();
        docs.extend(in_docs);
        let mut broken = Vec::new();
        for doc in &docs {
            let text = std::fs::read_to_string(doc).unwrap();
            for link in markdown_links(&text) {
                let target = link.split('#').next().unwrap_or_default();
                if target.is_empty() || link.contains("://") || link.starts_with("mailto:") {
                    continue;
                }
                let path = doc.parent().unwrap().join(target);
                if !path.exists() {
                    let rel = doc.strip_prefix(&root).unwrap().display();
                    broken.push(format!("{rel}: ({link})"));
                }
            }
        }
        assert!(
            broken.is_empty(),
            "links to nothing:\n{}",
            broken.join("\n")
        );
    }

    /// `ARCHITECTURE.md` names every crate (its folder and package) and
    /// every top-level folder of the repository.
    #[test]
    fn architecture_names_every_crate_and_folder() {
        let root = root();
        let arch = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
        let mut missing = Vec::new();
        for dir in crate_dirs(&root) {
            let folder = format!("`crates/{}`", dir.file_name().unwrap().to_string_lossy());
            let manifest: toml::Value =
                toml::from_str(&std::fs::read_to_string(dir.join("Cargo.toml")).unwrap()).unwrap();
            let package = format!("`{}`", manifest["package"]["name"].as_str().unwrap());
            for name in [folder, package] {
                if !arch.contains(&name) {
                    missing.push(name);
                }
            }
        }
        let mut top: Vec<String> = std::fs::read_dir(&root)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.path().is_dir())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !n.starts_with('.') && n != "target")
            .collect();
        top.sort();
        for name in top {
            if !(arch.contains(&format!("`{name}/`")) || arch.contains(&format!("`{name}`"))) {
                missing.push(format!("`{name}/`"));
            }
        }
        assert!(
            missing.is_empty(),
            "ARCHITECTURE.md does not name {}",
            missing.join(", ")
        );
    }
}
