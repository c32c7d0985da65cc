"""Planted mistake: the perpendicular orientation vector taken as (-sin, cos), so omega has the wrong sign."""
import numpy as np

from .paper import PaperFlock


class Simulator(PaperFlock):
    def controls(self, theta, HG, n_i):
        o = np.stack([np.cos(theta), np.sin(theta)], axis=1)
        o_perp = np.stack([-np.sin(theta), np.cos(theta)], axis=1)   # wrong: should be (sin, -cos)
        k = self.k_f / n_i
        return -k * np.sum(o * HG, axis=1), k * np.sum(o_perp * HG, axis=1)
