"""The report stage: our results beside the thesis's, as Markdown and self-contained HTML."""
