"""A skorch callback that records the Stage 2 network as training begins (shared by tests)."""

from skorch.callbacks import Callback


class TrainBegin(Callback):
    """Record each parameter, its learning rate and the optimiser's groups at train begin."""

    def initialize(self):
        self.weights_ = self.rates_ = None
        return self

    def on_train_begin(self, net, **kwargs):
        named = dict(net.module_.named_parameters())
        rate = {id(p): g["lr"] for g in net.optimizer_.param_groups for p in g["params"]}
        self.weights_ = {name: p.detach().clone() for name, p in named.items()}
        self.rates_ = {name: rate[id(p)] for name, p in named.items()}
        self.n_groups_ = len(net.optimizer_.param_groups)
