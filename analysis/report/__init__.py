"""The whole declared analysis in one call, and its text, APA and HTML renderings."""
