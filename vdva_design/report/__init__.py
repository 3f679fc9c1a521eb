"""What a reviewer reads: the Markdown report, the design figures and the design files.
"""
