"""The measurement chain's room (docs/records.md, "The measurement chain"; issue 28): what
lies between the journal's motion and a record's samples, in one place.

    reading = gain * probe(position) + zero + drift * t + sum_k hum_k(t) + noise

- ``model``: ``MeasurementChain`` (the probes' low-pass, the speed sensor, per channel a
  gain, zero and drift), as the rig and the record state it; the trigger's latency bound;
- ``filters``: the probes' low-pass, the tachometer, the gains, as functions on arrays;
- ``instruments``: the virtual instrumentation, a simulation measured through a chain;
- ``spectrum``: the record's noise, its colour and level, the levitated samples;
- ``estimate``: what a record leaves unknown of its chain, estimated from its data;
- ``hum``: mains hum, tested on the record and profiled out of every comparison;
- ``zeros``: the probes' zeros and drifts, profiled out of every comparison;
- ``resolved``: a record resolved once with its rig and chain (``resolve``);
- ``report``: the chain as the JSON reports it.

Below ``simulation``, ``analysis`` and ``fitting``; it imports only records, the rig, the
effects and the levitated rotor (``rotordrop.levitation``).
"""
