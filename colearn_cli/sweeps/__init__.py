"""Many simulated participants: the headless simulated study, sweeps over variants and seeds, their measures and report, the Gymnasium env."""
