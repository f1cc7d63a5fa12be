"""Every certificate states its scope: it holds for the linear model only (issue 8 item 4).

The seed 000 statement is compared with the text proposed in ``docs/nonlinear.md`` section 5
(read from the document, not from the code); the seed 001 statement must name the linear quarter
car and the two effects the certificate leaves out (tyre contact, bump stops). Every
``gains/*.json`` that ``python -m synthesis all`` writes must carry it, and ``write_gains`` must
add it to any design it writes.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from synthesis.certificate import validity
from synthesis.gains import GainsError, write_gains
from synthesis.plant import plant_record, quarter_car
from synthesis.result import DesignResult

ROOT = Path(__file__).resolve().parent.parent
GAINS = ROOT / "gains"
DESIGNS = ("seed000_hinf", "seed000_refined", "seed001_cor1_sf", "seed001_ff_sf",
           "seed001_ff_sof", "seed001_full_sf", "seed001_full_sof")


def _norm(text):
    return re.sub(r"\s+", " ", text).strip()


def _doc_statement():
    """The quoted statement of docs/nonlinear.md section 5 (the block-quote lines)."""
    md = (ROOT / "docs" / "nonlinear.md").read_text()
    sec = md.split("## 5.", 1)[1].split("\n## ", 1)[0]
    quote = [ln[1:].strip() for ln in sec.splitlines() if ln.startswith(">")]
    assert quote, "docs/nonlinear.md section 5 has no quoted statement"
    text = _norm(" ".join(quote))
    assert text.startswith('"') and text.endswith('"'), text
    return text[1:-1]


def _gains(design):
    p = GAINS / f"{design}.json"
    if not p.is_file():
        pytest.fail(f"{p.relative_to(ROOT)} missing: run `python -m synthesis all` (make gains)")
    return json.loads(p.read_text())


def test_seed000_statement_is_the_documented_one():
    assert _norm(validity("000")) == _doc_statement()


def test_seed001_statement_names_what_is_left_out():
    s = validity("001")
    assert "linear quarter-car" in s and "only" in s
    assert "tyre contact" in s and "bump stops" in s and "docs/nonlinear.md" in s
    assert len(s) < len(validity("000"))


@pytest.mark.parametrize("design", DESIGNS)
def test_every_gains_file_states_validity(design):
    g = _gains(design)
    assert g["certificate"]["passed"] is True
    assert g["certificate"]["validity"] == validity(g["paper"])
    assert ("GB/T 4970" in g["certificate"]["validity"]) == (g["paper"] == "000")


def test_no_gains_file_without_validity():
    """Whatever designs exist now: none lacks the statement."""
    files = sorted(GAINS.glob("*.json"))
    assert len(files) >= len(DESIGNS)
    missing = [f.name for f in files if not json.loads(f.read_text())["certificate"].get("validity")]
    assert missing == []


def test_write_gains_adds_validity_and_rejects_unknown_paper(tmp_path):
    K = np.zeros((2, 8))
    rec = plant_record(quarter_car())
    res = DesignResult(name="t_validity", paper="001", K=K, gamma=1.0, method="test",
                       certificate={"passed": True, "checks": {}}, plant=rec)
    doc = json.loads(write_gains(res, out_dir=tmp_path).read_text())
    assert doc["certificate"]["validity"] == validity("001")
    assert "validity" not in res.certificate          # the design's own record is not mutated
    bad = DesignResult(name="t_bad", paper="002", K=K, gamma=1.0, method="test",
                       certificate={"passed": True, "checks": {}}, plant=rec)
    with pytest.raises(ValueError, match="'002'"):
        write_gains(bad, out_dir=tmp_path)
    assert not (tmp_path / "t_bad.json").exists()


def test_write_gains_refuses_a_design_without_its_plant(tmp_path):
    res = DesignResult(name="t_noplant", paper="001", K=np.zeros((1, 3)), gamma=1.0,
                       method="test", certificate={"passed": True, "checks": {}})
    with pytest.raises(GainsError, match="does not record the plant"):
        write_gains(res, out_dir=tmp_path)
    assert list(tmp_path.iterdir()) == []
