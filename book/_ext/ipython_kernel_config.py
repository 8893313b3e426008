# The book's kernels (book/_ext/media.py points IPYTHONDIR at a copy of this file):
# inline figures as SVG, vector in the HTML and in the PDF.
c = get_config()  # noqa: F821
c.InlineBackend.figure_formats = {"svg"}
