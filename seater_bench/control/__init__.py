"""The controllers: the vehicle model, the OCP transcriptions, the NLP and SQP solvers, the compiled
real-time iteration (rti/), and the factory with the per-thread solver cache."""
