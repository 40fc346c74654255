"""The dynamic check: Drake's SAP simulation of the finger and the hand (one scene builder and run loop).

* `sap`
* `hand`
"""
