"""Sampling checks: property checks over sampled states and the scale runs. Never PROVED.
"""
