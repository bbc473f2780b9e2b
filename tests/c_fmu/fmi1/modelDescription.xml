<?xml version="1.0" encoding="UTF-8"?>
<!-- Ramp1 (ramp1.c): FMI 1.0 co-simulation, stand-alone. x' = k + u, x(tStart) = x0. -->
<fmiModelDescription fmiVersion="1.0" modelName="Ramp1" modelIdentifier="Ramp1"
  guid="{5b0f7a52-3c2e-4f0b-9d3e-1a2b3c4d5e01}"
  description="x' = k + u with x(tStart) = x0, hand-written in C (test FMU)"
  generationTool="auvtrack tests" variableNamingConvention="flat"
  numberOfContinuousStates="0" numberOfEventIndicators="0">
  <UnitDefinitions>
    <BaseUnit unit="m"/>
    <BaseUnit unit="m/s"/>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" tolerance="1e-6"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" variability="continuous" causality="output"
      description="position, x0 + integral of k + u">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="u" valueReference="1" variability="continuous" causality="input"
      description="speed added to k, held over each step">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="k" valueReference="2" variability="parameter" causality="internal"
      description="constant speed">
      <Real unit="m/s" start="0.5" fixed="true"/>
    </ScalarVariable>
    <ScalarVariable name="x0" valueReference="3" variability="parameter" causality="internal"
      description="x at the start time">
      <Real unit="m" start="1" fixed="true"/>
    </ScalarVariable>
    <ScalarVariable name="steps" valueReference="4" variability="discrete" causality="output"
      description="number of steps taken">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="positive" valueReference="5" variability="discrete" causality="output"
      description="x &gt; 0">
      <Boolean/>
    </ScalarVariable>
  </ModelVariables>
  <Implementation>
    <CoSimulation_StandAlone>
      <Capabilities canHandleVariableCommunicationStepSize="true" canHandleEvents="true"
        canRejectSteps="false" canInterpolateInputs="false" maxOutputDerivativeOrder="0"
        canRunAsynchronuously="false" canSignalEvents="false"
        canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"/>
    </CoSimulation_StandAlone>
  </Implementation>
</fmiModelDescription>
