"""The HTML report shows what the Markdown report says: rendered Markdown, raw HTML escaped."""

from __future__ import annotations

from trajsynth.report.build import Section
from trajsynth.report.render import to_html


def test_markdown_text_is_rendered_not_pasted():
    section = Section(title="t-SNE", text=["### t-SNE clusters\n\n## cluster 0\n- Twist the knob\n- **Push** it"])
    page = to_html("Report", "The *intro*.", [section])
    assert "<h3>t-SNE clusters</h3>" in page and "<h2>cluster 0</h2>" in page
    assert "<li>Twist the knob</li>" in page and "<strong>Push</strong>" in page and "<em>intro</em>" in page
    assert "###" not in page and "**" not in page


def test_raw_html_in_the_text_is_escaped():
    page = to_html("Report", "", [Section(title="s", text=["a <script>alert(1)</script> b"])])
    assert "<script>" not in page and "&lt;script&gt;" in page


def test_tables_show_what_a_reader_wants_not_pandas_leftovers():
    """No 0, 1, 2 index column, no empty header row for an index or column-axis name, whole numbers
    without .0 and others to 4 significant digits."""
    import pandas as pd

    from trajsynth.report.render import display_table

    wide = pd.DataFrame({"method": ["a", "b"], "protocol": ["fair", "fair"], "dtw": [5500.0, 12.3456789]})
    wide = wide.pivot(index="method", columns="protocol", values="dtw")
    page = to_html("Report", "", [Section(title="s", tables=[("t", wide)])])
    assert "<th>method</th>" in page and "<th>protocol</th>" not in page  # one header row
    assert "<td>5500</td>" in page and "<td>12.35</td>" in page and "5500.0" not in page
    plain = display_table(pd.DataFrame({"x": [0.5, float("nan")]}))
    assert list(plain.columns) == ["x"] and list(plain["x"]) == ["0.5", ""]  # no index column, NaN empty


def test_a_stages_own_markdown_sits_under_its_section():
    from trajsynth.report.build import demote_headings

    text = "# t-SNE clusters\n\n## cluster 0\n- a\n#not a heading\n"
    assert demote_headings(text, 2) == "### t-SNE clusters\n\n#### cluster 0\n- a\n#not a heading\n"
    page = to_html("Report", "", [Section(title="s", text=[demote_headings(text, 2)])])
    assert "<h2>cluster 0</h2>" not in page and "<h4>cluster 0</h4>" in page
