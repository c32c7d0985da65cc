"""Planted mistake: s_ij = exp(lambda tanh(d - d_nom)), the /2 inside tanh dropped."""
import numpy as np

from .paper import PaperFlock


class Simulator(PaperFlock):
    def s(self, d):
        return np.exp(self.lam * np.tanh(d - self.d_nom))   # wrong: tanh((d - d_nom) / 2)
