"""glTF-Validator's own test corpus (../shared/corpora/gltf-validator, 372 assets, each with the
validator's report beside it) through the viewer's loader: no exception but the viewer's own
error, no file slow to read, no file the validator calls valid refused but one, and every
refusal naming the file and a JSON pointer or a reason.

The one valid file that is refused on purpose is base/data/buffer/non_relative_uri.gltf: its
buffer's URI is `http://example.com/buffer.bin`. The viewer reads nothing outside the scene's
folder, so a file that names such a URI is refused whole rather than drawn without it (even
though nothing in this one reads that buffer)."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest

from viewer.errors import SceneError
from viewer.scene import load_scene

CORPUS = Path(__file__).resolve().parents[2] / "shared" / "corpora" / "gltf-validator"
REFUSED_ON_PURPOSE = {"base/data/buffer/non_relative_uri.gltf"}
SLOW_SECONDS = 10.0  # a hang guard, not a timing test: the slowest file loads in well under a second
# What a refusal names after the file: a JSON pointer, or one of the document-level reasons.
REASON = re.compile(r"(^|\s|\()/[A-Za-z]|no readable geometry|is not (a GLB|valid glTF JSON|UTF-8|glTF)|GLB |truncated|"
                    r"too short|empty \(0 bytes\)|requires the extension|refuses the|version")


def corpus_files() -> list[Path]:
    if not CORPUS.is_dir():
        return []
    return sorted(p for p in CORPUS.rglob("*") if p.suffix in (".gltf", ".glb") and Path(f"{p}.report.json").exists())


@pytest.fixture(scope="module")
def outcomes() -> dict[str, tuple[int, str | None, float]]:
    """Per asset: the validator's error count, the refusal (None where it loaded), seconds."""
    files = corpus_files()
    if not files:
        pytest.skip("../shared/corpora/gltf-validator is not here (tests read corpora from ../shared, never from the repo)")
    out = {}
    for path in files:
        errors = json.loads(Path(f"{path}.report.json").read_text())["issues"]["numErrors"]
        t0 = time.perf_counter()
        try:
            load_scene(str(path))
            refusal = None
        except SceneError as exc:  # anything else fails the test here, with its traceback
            refusal = str(exc)
        out[str(path.relative_to(CORPUS))] = (errors, refusal, time.perf_counter() - t0)
    return out


def test_the_whole_corpus_is_read(outcomes):
    assert len(outcomes) >= 370, len(outcomes)
    slow = {name: round(t, 1) for name, (_, _, t) in outcomes.items() if t > SLOW_SECONDS}
    assert not slow, slow


def test_no_valid_file_is_refused_but_the_one_with_an_http_uri(outcomes):
    refused = {name: why for name, (errors, why, _) in outcomes.items() if errors == 0 and why is not None}
    assert set(refused) == REFUSED_ON_PURPOSE, refused
    assert "refuses the external URI 'http://example.com/buffer.bin'" in refused["base/data/buffer/non_relative_uri.gltf"]
    valid = sum(errors == 0 for errors, _, _ in outcomes.values())
    assert valid >= 125, valid  # the corpus' valid files (129 at the commit in SOURCE.md) are all here


def test_every_refusal_names_the_file_and_what_is_wrong(outcomes):
    for name, (_, why, _) in outcomes.items():
        if why is None:
            continue
        path = str(CORPUS / name)
        assert why.startswith(f"{path}: "), why
        assert REASON.search(why[len(path) + 2:]), why
        assert "\n" not in why, why


def test_files_the_validator_faults_are_mostly_drawn_in_part(outcomes):
    """The reader draws what it can: of the files with errors, most load (a broken object is
    skipped); what is refused is a broken container, JSON or version, an unknown required
    extension, or a scene whose geometry is all broken."""
    faulted = [why for errors, why, _ in outcomes.values() if errors > 0]
    refused = [why for why in faulted if why is not None]
    assert len(faulted) > 200 and len(refused) < 0.15 * len(faulted), (len(faulted), len(refused))
