"""The Drake scene: the diagram of a cell and a wall and its state (:mod:`.diagram`), its
collision, clearance and ray queries (:mod:`.queries`), the tool's collision geometry
(:mod:`.tool`), the conservative sweep checker (:mod:`.sweep`) and the model package
(:mod:`.models`).
"""
