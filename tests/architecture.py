"""Checks the workspace's architecture (run by tests/all.sh; Python's standard library only):
- each crate depends only on the crates of lower layers (README: rng, aif, embodiment, study,
  report, the application layer app, then the front ends cli and python);
- inside a crate, no module imports another in a circle (`crate::a` in b and `crate::b` in a,
  or longer), tests aside; the same among the sub-modules of one module (`super::x` or
  `crate::m::x` in `m/y.rs` and back);
- no `serde_json::Value` in crates/report/src (typed results between the study and the report);
- no function in crates/*/src longer than 80 lines, test modules and generated tables aside.
Exits 1 naming what is wrong."""
import os
import re
import sys

LAYERS = {"rng": 1, "lsl": 1, "aif": 2, "embodiment": 3, "study": 4, "report": 5, "app": 6, "cli": 7, "python": 7}
CRATE_OF = {"uee-rng": "rng", "uee-aif": "aif", "uee-embodiment": "embodiment", "uee-study": "study",
            "uee-report": "report", "uee-app": "app", "uee": "cli", "uee-python": "python"}
root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
problems = []


def crate_dependencies(crate):
    text = open(os.path.join(root, "crates", crate, "Cargo.toml")).read()
    deps = text.split("[dependencies]", 1)[1].split("\n[", 1)[0]
    return [CRATE_OF[m] for m in re.findall(r"^(uee[-a-z]*)\s*(?:\.workspace|=)", deps, re.M) if m in CRATE_OF]


def module_graph(src):
    graph = {}
    for dirpath, _, files in os.walk(src):
        for f in files:
            if not f.endswith(".rs"):
                continue
            path = os.path.join(dirpath, f)
            parts = os.path.relpath(path, src)[:-3].split(os.sep)
            if parts[-1] in ("mod", "lib", "main"):
                parts = parts[:-1]
            if not parts:
                continue
            text = open(path).read()
            text = re.sub(r"#\[cfg\(test\)\]\s*mod tests\s*\{.*", "", text, flags=re.S)
            text = re.sub(r"//.*", "", text)
            used = graph.setdefault(parts[0], set())
            used.update(m for m in re.findall(r"crate::([a-z_0-9]+)", text) if m != parts[0])
    return graph


def submodule_graphs(src):
    """For each module with sub-modules (`m/x.rs`), the graph of its sub-modules' imports of one
    another (`super::y` or `crate::m::y` in `m/x.rs`; the parent's own items are not an edge)."""
    graphs = {}
    for dirpath, _, files in os.walk(src):
        for f in files:
            if not f.endswith(".rs") or f == "mod.rs":
                continue
            rel = os.path.relpath(os.path.join(dirpath, f), src)[:-3].split(os.sep)
            if len(rel) < 2:
                continue
            parent, name = "::".join(rel[:-1]), rel[-1]
            siblings = {x[:-3] for x in os.listdir(dirpath) if x.endswith(".rs") and x != "mod.rs"}
            siblings |= {d for d in os.listdir(dirpath) if os.path.isdir(os.path.join(dirpath, d))}
            text = open(os.path.join(dirpath, f)).read()
            text = re.sub(r"#\[cfg\(test\)\]\s*mod tests\s*\{.*", "", text, flags=re.S)
            text = re.sub(r"//.*", "", text)
            used = set(re.findall(r"\bsuper::([a-z_0-9]+)", text))
            used |= set(re.findall(r"crate::" + re.escape(parent) + r"::([a-z_0-9]+)", text))
            graphs.setdefault(parent, {}).setdefault(name, set()).update(u for u in used if u in siblings and u != name)
    return graphs


def cycle(graph):
    state, stack = {}, []

    def visit(u):
        state[u] = 1
        stack.append(u)
        for v in sorted(graph.get(u, ())):
            if v not in graph:
                continue
            if state.get(v) == 1:
                return stack[stack.index(v):] + [v]
            if not state.get(v):
                found = visit(v)
                if found:
                    return found
        stack.pop()
        state[u] = 2
        return None

    for u in sorted(graph):
        if not state.get(u):
            found = visit(u)
            if found:
                return found
    return None


for crate, layer in LAYERS.items():
    for dep in crate_dependencies(crate):
        if LAYERS[dep] >= layer:
            problems.append(f"crates/{crate} (layer {layer}) depends on crates/{dep} (layer {LAYERS[dep]})")
    src = os.path.join(root, "crates", crate, "src")
    found = cycle(module_graph(src))
    if found:
        problems.append(f"crates/{crate}: modules import each other in a circle: {' -> '.join(found)}")
    for parent, graph in sorted(submodule_graphs(src).items()):
        found = cycle(graph)
        if found:
            problems.append(f"crates/{crate}/src/{parent.replace('::', '/')}: sub-modules import each other in a "
                            f"circle: {' -> '.join(found)}")

for dirpath, _, files in os.walk(os.path.join(root, "crates", "report", "src")):
    for f in files:
        text = open(os.path.join(dirpath, f)).read()
        if re.search(r"serde_json::Value|use serde_json::\{[^}]*\bValue\b", text):
            problems.append(f"{os.path.join(dirpath, f)}: uses serde_json::Value")

MAX_FUNCTION_LINES = 80
FN = re.compile(r"^(\s*)(?:pub(?:\([a-z]+\))? )?(?:const )?(?:unsafe )?fn (\w+)")


def long_functions(path):
    """(name, first line, length) of each function over MAX_FUNCTION_LINES lines, from its `fn`
    line to the `}` at the same indentation (rustfmt's layout), the test module aside."""
    lines = open(path).read().split("\n")
    end = next((i for i, l in enumerate(lines) if l.startswith("#[cfg(test)]")), len(lines))
    i = 0
    while i < end:
        m = FN.match(lines[i])
        if not m:
            i += 1
            continue
        j = i
        while j < end and not lines[j].rstrip().endswith(("{", ";")):
            j += 1
        if j >= end or lines[j].rstrip().endswith(";"):
            i = j + 1
            continue
        k = j + 1
        while k < end and lines[k] != m.group(1) + "}":
            k += 1
        if k - i + 1 > MAX_FUNCTION_LINES:
            yield m.group(2), i + 1, k - i + 1
        i = k + 1


for crate in LAYERS:
    for dirpath, _, files in os.walk(os.path.join(root, "crates", crate, "src")):
        for f in sorted(files):
            if f.endswith(".rs") and not f.endswith("_tables.rs"):
                path = os.path.join(dirpath, f)
                for name, line, n in long_functions(path):
                    problems.append(f"{os.path.relpath(path, root)}:{line}: fn {name} has {n} lines "
                                    f"(at most {MAX_FUNCTION_LINES}; split it)")

if problems:
    print("architecture:", *problems, sep="\n  ")
    sys.exit(1)
print("architecture: layers respected, no circular imports, no serde_json::Value in the report, "
      f"no function over {MAX_FUNCTION_LINES} lines")
