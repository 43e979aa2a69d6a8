"""The sans-I/O core (docs/architecture.md, "Core"): what every node, backend and experiment shares.

Nothing here opens a file, a socket or a process, or imports simpy or zenoh (a test checks):
node logic takes events and returns actions (`actions`), the actions are carried out by one
interpreter (`interpreter`) that encodes (`wire`, `codec`), counts (`accounting`) and checks
links (`topology`) for whichever backend drives it; `seeds` is the one seeding recipe;
`experiment` says what a backend needs to run a swarm and `record` what it gives back.
"""
