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
