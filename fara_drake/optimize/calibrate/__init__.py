"""`fara-drake calibrate`: the model values the paper did not publish, identified from its
tables; and the calibrated-model file that `reproduce --model` reads."""
