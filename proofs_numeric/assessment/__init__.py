"""Assessment and attribution: readings of the paper, claim-level verdicts, theorem trees, root causes.
"""
