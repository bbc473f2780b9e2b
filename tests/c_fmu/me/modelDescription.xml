<?xml version="1.0" encoding="UTF-8"?>
<!-- Decay (decay.c): FMI 2.0 Model Exchange; x' = -k x + u, reset to x_reset at x = level,
     x sampled every period. -->
<fmiModelDescription fmiVersion="2.0" modelName="Decay" guid="{3e7c9a1b-5d2f-4a60-b8c4-6d7e8f9a0b04}"
  description="x' = -k x + u with a state event (reset at a level) and time events (sampling); hand-written in C (test FMU)"
  generationTool="auvtrack tests" variableNamingConvention="flat" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="Decay" needsExecutionTool="false"
    completedIntegratorStepNotNeeded="true" canGetAndSetFMUstate="false"
    canSerializeFMUstate="false" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="3" tolerance="1e-8"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous"
      initial="exact" description="the state; its start value is x at the start time">
      <Real start="1"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="1" causality="local" variability="continuous"
      initial="calculated" description="-k x + u">
      <Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="2" causality="parameter" variability="fixed"
      initial="exact" description="decay rate, >= 0">
      <Real unit="1/s" start="1"/></ScalarVariable>
    <ScalarVariable name="level" valueReference="3" causality="parameter" variability="fixed"
      initial="exact" description="x is reset when it falls to this level">
      <Real start="0.5"/></ScalarVariable>
    <ScalarVariable name="x_reset" valueReference="4" causality="parameter" variability="fixed"
      initial="exact" description="x after a reset">
      <Real start="1"/></ScalarVariable>
    <ScalarVariable name="period" valueReference="5" causality="parameter" variability="fixed"
      initial="exact" description="sample period, > 0">
      <Real unit="s" start="0.25"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="6" causality="input" variability="continuous"
      description="input added to x'">
      <Real start="0"/></ScalarVariable>
    <ScalarVariable name="sample" valueReference="7" causality="output" variability="discrete"
      initial="calculated" description="x at the latest sample time">
      <Real/></ScalarVariable>
    <ScalarVariable name="resets" valueReference="8" causality="output" variability="discrete"
      initial="calculated" description="number of resets so far">
      <Integer/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies="1"/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies="1 3 7"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1 3 7"/>
      <Unknown index="8" dependencies="1"/>
      <Unknown index="9" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
