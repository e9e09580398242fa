<?xml version="1.0"?>
<!-- Thrust is computed directly by the engine. -->
<direct name="Direct">
</direct>
