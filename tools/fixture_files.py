"""Where the golden-value scripts write: tests/fixtures/<kind>/, as indented JSON with a final
newline, so that regenerating unchanged values gives byte-identical files."""
import json
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def fixture_dir(kind):
    """tests/fixtures/<kind>, created if missing."""
    path = os.path.join(ROOT, "tests", "fixtures", kind)
    os.makedirs(path, exist_ok=True)
    return path


def dump(kind, name, obj):
    """Writes ``obj`` to tests/fixtures/<kind>/<name> and says so."""
    path = os.path.join(fixture_dir(kind), name)
    with open(path, "w") as f:
        json.dump(obj, f, indent=1)
        f.write("\n")
    print(f"wrote {os.path.relpath(path, ROOT)}")
