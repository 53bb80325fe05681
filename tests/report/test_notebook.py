"""The notebook face: HTML and DataFrames of a comparison and a sweep, and
examples/notebook.ipynb run top to bottom."""

import base64
import dataclasses
import html
import io
import json
import re
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from compare.analysis.comparison import compare_scene
from compare.io.png import encode_png
from compare.render.cache import Cache
from compare.report import notebook
from compare.report.format import fmt, pct, signed_pct

from tests.conftest import ROOT, SCENES

NOTEBOOK = ROOT / "examples" / "notebook.ipynb"
DATA_URI = "data:image/png;base64,"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return compare_scene(
        SCENES / "soft_shadows.toml", quality="tiny", cache=Cache(tmp_path_factory.mktemp("cache"))
    )


def _images(text: str) -> list[np.ndarray]:
    """The pixels of every data-URI PNG in ``text``."""
    from PIL import Image

    out = []
    for payload in re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text):
        with Image.open(
            io.BytesIO(base64.b64decode(payload, validate=True)), formats=["PNG"]
        ) as im:
            out.append(np.array(im.convert("RGB")))
    return out


def _assert_self_contained(text: str):
    lowered = text.lower()
    for bad in (
        "http://",
        "https://",
        "<link",
        "<script",
        "<style",
        "<iframe",
        "url(",
        "@import",
        "file:",
        "//cdn",
    ):
        assert bad not in lowered, bad
    for src in re.findall(r'\b(?:src|href)="([^"]*)"', text):
        assert src.startswith(DATA_URI), src[:60]


# ----------------------------------------------------------------------------
# A comparison


def test01_html_has_the_headline_images_and_attribution(tiny):
    text = tiny._repr_html_()
    assert text == notebook.comparison_html(tiny)
    h = tiny.headline()
    for key in ("rmse", "energy_ratio", "flip", "delta_e_mean"):
        assert html.escape(fmt(h[key])) in text, key
    assert html.escape(h["largest_step"]) in text
    if h["largest_step_reduction"] is not None:
        assert html.escape(signed_pct(h["largest_step_share"])) + " of the error" in text
        cut = f"modelling it alone would cut the total MSE by {pct(h['largest_step_reduction'])}"
        assert html.escape(cut) in text
    assert html.escape(tiny.attribution.criterion) in text  # the headline's rule, in words
    assert "MSE share" not in text and "of the MSE)" not in text
    assert text.count(DATA_URI) == 3
    for step in tiny.attribution.steps:
        assert html.escape(step.label) in text and html.escape(step.definition) in text
        assert fmt(step.rmse) in text and html.escape(signed_pct(step.share)) in text
        assert html.escape(pct(step.error_if_modelled)) in text
    for c in tiny.attribution.cancellations:
        assert html.escape(c.sentence()[1:]) in text
    a = tiny.attribution
    if a.ambient_recovers is None:
        assert html.escape(a.ambient_recovers_reason) in text and "undefined" in text
    else:
        assert html.escape(pct(a.ambient_recovers)) in text
    assert fmt(tiny.attribution.total_rmse) in text
    assert html.escape(tiny.validation.verdict) in text
    for key in tiny.metrics:
        assert html.escape(tiny.images[key].label) in text
    _assert_self_contained(text)
    assert len(text.encode()) < 100_000


def test01_html_says_cancellations_and_why_ambient_is_undefined(tiny):
    """A cancelling pair is a sentence; an undefined "ambient recovers" gives its
    reason instead of a number; a negative share prints with its sign."""
    from compare.analysis.attribution import Cancellation

    a = tiny.attribution
    pair = Cancellation("indirect", "ambient", "indirect light", "ambient term", -0.8, 1.37, 0.66)
    steps = tuple(
        dataclasses.replace(s, share=-0.2506) if s.key == "indirect" else s for s in a.steps
    )
    a = dataclasses.replace(
        a,
        steps=steps,
        cancellations=(pair,),
        ambient_recovers=None,
        ambient_recovers_reason="the indirect step's energy is within its noise of 0",
    )
    text = dataclasses.replace(tiny, attribution=a)._repr_html_()
    assert (
        "The step “ambient term” cancels 137 % of the energy of the step “indirect light”, "
        "but not pixel by pixel (66 % of its RMSE is left)." in text
    )
    assert "undefined: the indirect step&#x27;s energy is within its noise of 0" in text
    assert "-25.1 %" in text


def test02_images_are_the_project_display_conversion(tiny):
    """Reference, classic and normalized, at the comparison's exposure, pixel for
    pixel what write_png would write (tiny: no shrinking)."""
    for exposure in (tiny.exposure, tiny.exposure + 1.5):
        c = dataclasses.replace(tiny, exposure=exposure)
        shown = _images(c._repr_html_())
        assert len(shown) == 3
        for pixels, key in zip(shown, ("R4", "classic", "normalized")):
            expected, _ = encode_png("x.png", c.image(key), exposure=exposure)
            np.testing.assert_array_equal(pixels, expected)
    assert not np.array_equal(_images(tiny._repr_html_())[0], shown[0])


def test03_text_is_escaped(tiny):
    evil = '<img src=x onerror=alert(1)> & "quoted"'
    c = dataclasses.replace(tiny, scene=dataclasses.replace(tiny.scene, name=evil))
    text = c._repr_html_()
    assert evil not in text
    assert html.escape(evil) in text
    _assert_self_contained(text)


def test04_big_images_are_shrunk_to_the_budget():
    rng = np.random.default_rng(1)
    big = rng.uniform(0.0, 1.0, (288, 384, 3))  # noise: the worst case for PNG
    entry = SimpleNamespace(label="x", same_as=None)
    c = SimpleNamespace(
        images={"R4": entry, "classic": entry, "normalized": entry},
        image=lambda key: big,
        exposure=0.0,
    )
    pictures, factor, scale = notebook._pictures(c)
    assert len(pictures) == 3 and factor > 1
    assert sum(len(uri) for _, _, uri in pictures) <= notebook.IMAGE_BUDGET
    # the box filter keeps the mean radiance
    assert notebook._shrink(big[:288, :384], 3).mean() == pytest.approx(big.mean())
    assert notebook._shrink(np.ones((5, 7, 3)), 2).shape == (3, 4, 3)


def test05_dataframe_of_the_variants(tiny):
    pd = pytest.importorskip("pandas", reason="to_dataframe() needs pandas")
    df = tiny.to_dataframe()
    assert isinstance(df, pd.DataFrame)
    keys = list(next(iter(tiny.metrics.values())))
    assert list(df.index) == list(tiny.metrics) and df.index.name == "variant"
    assert list(df.columns) == keys
    assert df.shape == (len(tiny.metrics), len(keys))
    assert {"rmse", "energy_ratio", "flip", "delta_e_mean", "ssim"} <= set(df.columns)
    assert all(str(t) == "float64" for t in df.dtypes)
    for variant, results in tiny.metrics.items():
        for key, result in results.items():
            value = df.loc[variant, key]
            assert (
                np.isnan(value) if result.value is None else value == pytest.approx(result.value)
            ), (variant, key)
    assert df.attrs["labels"]["classic"] == tiny.images["classic"].label
    assert df.attrs["scene"] == tiny.scene.name


def test06_dataframe_without_pandas_says_so(tiny, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match="needs pandas"):
        tiny.to_dataframe()
    with pytest.raises(ImportError, match="needs pandas"):
        notebook.sweep_dataframe(SimpleNamespace(scene="s", field="f", rows=()))


# ----------------------------------------------------------------------------
# A sweep (hand-made results)


def _row(i, **fields):
    return {
        **fields,
        "rmse": 0.01 * i,
        "energy_ratio": 1.0 + i,
        "flip": 0.1,
        "delta_e_mean": 2.0,
        "largest_step": "soft shadows <& light extent>",
        "largest_step_share_of_error": 0.5,
        "largest_step_reduction": 0.25 * i,
        "validation": "pass",
        "model_rmse": 0.001 * i,
        "model_energy": -0.1,
        "area_rmse": 0.002 * i,
        "area_energy": 0.2,
        "spectra_rmse": 0.0,
        "spectra_energy": 0.0,
        "total_rmse": 0.0123 * i,
        "total_energy": 0.1,
    }


OLD_1D = SimpleNamespace(
    scene="soft<shadows>",
    field="lights[0].shape.size",
    rows=tuple(_row(i, value=v) for i, v in enumerate((0.5, 1.0, 2.0), 1)),
)
NEW_1D = SimpleNamespace(
    scene="soft",
    field="materials.ball.shininess",
    fields=("materials.ball.shininess",),
    rows=tuple(
        {"value": v, **_row(i, **{"materials.ball.shininess": v})}
        for i, v in enumerate((5.0, 500.0), 1)
    ),
)
GRID = SimpleNamespace(
    scene="soft",
    field="a.x",
    fields=("a.x", "b[0].y"),
    rows=tuple(
        _row(i, **{"a.x": a, "b[0].y": b})
        for i, (a, b) in enumerate([(1.0, 10.0), (1.0, 20.0), (2.0, 10.0), (2.0, 20.0)], 1)
    ),
)


@pytest.mark.parametrize("result", [OLD_1D, NEW_1D, GRID], ids=["old-1d", "1d", "grid"])
def test07_sweep_dataframe(result):
    pytest.importorskip("pandas", reason="to_dataframe() needs pandas")
    fields = getattr(result, "fields", (result.field,))
    df = notebook.sweep_dataframe(result)
    assert df.shape[0] == len(result.rows)
    assert list(df.columns[: len(fields)]) == list(fields)
    assert "value" not in df.columns  # a one-field sweep's value is its field's column
    for name in ("total_rmse", "rmse", "area_rmse", "model_energy", "validation"):
        assert name in df.columns
    values = [r.get(fields[0], r.get("value")) for r in result.rows]
    assert list(df[fields[0]]) == values
    assert list(df["total_rmse"]) == [r["total_rmse"] for r in result.rows]
    assert df.attrs["fields"] == tuple(fields)


@pytest.mark.parametrize("result", [OLD_1D, NEW_1D, GRID], ids=["old-1d", "1d", "grid"])
def test08_sweep_html(result):
    text = notebook.sweep_html(result)
    fields = getattr(result, "fields", (result.field,))
    assert html.escape(result.scene) in text and "<shadows>" not in text
    for f in fields:
        assert html.escape(f) in text
    assert text.count("<tr>") == len(result.rows) + 1
    for r in result.rows:
        assert fmt(r["total_rmse"]) in text and fmt(r["area_rmse"]) in text
    assert "soft shadows &lt;&amp; light extent&gt;" in text
    assert "its modelling cuts the MSE by" in text
    for r in result.rows:
        assert pct(r["largest_step_reduction"]) in text
    assert "area RMSE" in text and "spectra RMSE" not in text  # zero everywhere: named below
    assert "left out: spectra" in text
    _assert_self_contained(text)


def test09_sweep_result_delegates():
    from compare.analysis.sweep import SweepResult

    assert hasattr(SweepResult, "_repr_html_") and hasattr(SweepResult, "to_dataframe"), (
        "SweepResult lost its notebook display"
    )  # a failure, never a skip
    result = SweepResult(OLD_1D.scene, OLD_1D.field, OLD_1D.rows)
    assert result._repr_html_() == notebook.sweep_html(result)
    pytest.importorskip("pandas", reason="to_dataframe() needs pandas")
    assert result.to_dataframe().equals(notebook.sweep_dataframe(result))


# ----------------------------------------------------------------------------
# The example notebook


def test10_notebook_is_stored_without_outputs():
    nbformat = pytest.importorskip(
        "nbformat", reason="reading examples/notebook.ipynb needs nbformat"
    )
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert 5 <= len(nb.cells) <= 8 and code
    assert all(c.outputs == [] and c.execution_count is None for c in code)
    assert nb.metadata.kernelspec.name == "python3"
    source = "\n".join(c.source for c in code)
    for call in (
        "import compare.api",
        "lc.load_scene(",
        "lc.compare_scene(",
        'quality="tiny"',
        ".to_dataframe()",
        "lc.sweep(",
    ):
        assert call in source, call


def _kernel(tmp_path, monkeypatch) -> str:
    """The name of a kernel that runs this interpreter (this venv): ``python3``
    where it does (jupyter_client runs a spec's plain ``python`` as
    sys.executable), else a spec for sys.executable registered in a
    temporary Jupyter path."""
    from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel

    plain = {"python", f"python{sys.version_info[0]}", "python%d.%d" % sys.version_info[:2]}
    try:
        argv = KernelSpecManager().get_kernel_spec("python3").argv
        if argv and (
            argv[0] in plain or Path(argv[0]).absolute() == Path(sys.executable).absolute()
        ):
            return "python3"
    except NoSuchKernel:
        pass
    folder = tmp_path / "jupyter" / "kernels" / "lighting-compare-test"
    folder.mkdir(parents=True)
    (folder / "kernel.json").write_text(
        json.dumps(
            {
                "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                "display_name": "lighting-compare test",
                "language": "python",
            }
        )
    )
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    return "lighting-compare-test"


@pytest.mark.slow
def test11_notebook_runs_top_to_bottom(tmp_path, monkeypatch):
    nbclient = pytest.importorskip(
        "nbclient", reason="running examples/notebook.ipynb needs nbclient"
    )
    nbformat = pytest.importorskip(
        "nbformat", reason="running examples/notebook.ipynb needs nbformat"
    )
    pytest.importorskip("ipykernel", reason="running examples/notebook.ipynb needs ipykernel")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell("import sys; print(sys.prefix)"))
    monkeypatch.chdir(ROOT)
    client = nbclient.NotebookClient(
        nb,
        timeout=300,
        kernel_name=_kernel(tmp_path, monkeypatch),
        resources={"metadata": {"path": str(ROOT)}},
    )
    client.execute()  # raises CellExecutionError naming the cell on any error

    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    htmls = [o.data["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    comparison = [h for h in htmls if h.count(DATA_URI) == 3]
    assert len(comparison) == 1 and "model mismatch" in comparison[0]
    _assert_self_contained(comparison[0])
    assert any("<table" in h and "lights[0].shape.size" in h for h in htmls if h not in comparison)
    assert sum("dataframe" in h for h in htmls) >= 2  # the metrics and the sweep as tables
    assert outputs[-1].text.strip() == sys.prefix  # the kernel ran this venv
