"""The network: parameters and their blob (``params``, ``blob``), the bit-exact reference inference
(``reference`` and one ``*_ref`` module per mechanism), and the torch modules used for training."""
