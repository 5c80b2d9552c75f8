"""The secure bus: its Zenoh config files (`nad secure-bus`) and the access control derived from the dataflow."""
