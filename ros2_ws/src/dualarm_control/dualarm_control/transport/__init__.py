"""How the nodes' messages travel, and how a node runs.

CDR codecs and endpoints, the intra-process bus, QoS, scheduling and the executor a node
runs on: no laws, no node shells.
"""
