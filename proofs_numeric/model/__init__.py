"""The claim model: the registry of the paper's claims (and the toolkit's proposals) with their search
spaces. Verdicts come from checkers, never from here.
"""
