"""Helpers every tool package uses.

paths -- the checkout's folders (found from this file, so a moved checkout works)
files -- the one atomic file writer and the marked-block replacement in documents
"""
