<root BTCPP_format="4" main_tree_to_execute="Grasp">
  <include path="common.xml" />
  <!-- Grasp the target: candidates by the learned criterion, n_f by the learned approach (or
       the nearest candidate), optional aim offset, the Jacobian correction, optional wrist
       roll and pre-shape pose, a path that keeps off the target, then act and classify. -->
  <BehaviorTree ID="Grasp">
    <Sequence name="Grasp">
      <ObserveScene name="ObserveScene" />
      <SelectTarget name="SelectTarget" label="{target}" />
      <SelectCandidates name="SelectCandidates" />
      <AvoidObstacles name="AvoidObstacles" _skipIf="!avoid_obstacles" />
      <SubTree ID="ChooseByCosine" _autoremap="true" _skipIf="approach != 'cosine'" />
      <ChooseFinalNode name="ChooseByFeature" mode="feature" _skipIf="approach != 'nearest'" />
      <OffsetTarget name="OffsetTarget" _skipIf="!offset" />
      <CorrectWithJacobian name="CorrectWithJacobian" />
      <WristFromExamples name="WristFromExamples" by_shape="{wrist_by_shape}" _skipIf="!wrist" />
      <Preshape name="Preshape" _skipIf="!preshape" />
      <PlanPath name="PlanPath" avoid_target="true" avoid_obstacles="{avoid_obstacles}" />
      <SubTree ID="ActAndClassify" _autoremap="true" />
    </Sequence>
  </BehaviorTree>
  <TreeNodesModel>
    <SubTree ID="Grasp">
      <input_port name="approach" type="std::string" default="cosine">cosine: n_f by the learned approach rule C(g_f, o); nearest: the candidate the learned centre feature ranks first</input_port>
      <input_port name="preshape" type="bool" default="true">go first to the pre-shape pose before the final node</input_port>
      <input_port name="wrist" type="bool" default="false">the wrist roll of the nearest past success</input_port>
      <input_port name="offset" type="bool" default="false">aim at the learned offset from the target's centre</input_port>
      <input_port name="avoid_obstacles" type="bool" default="false">keep the final node's hand and the path off the other objects seen at home (beyond the paper)</input_port>
      <input_port name="near_examples" type="bool" default="false">among the candidates the cosine rule admits, the pose nearest a past success (beyond the paper)</input_port>
      <input_port name="wrist_by_shape" type="double" default="0.0">the wrist's example chosen by the target's major axis too, by this weight (beyond the paper)</input_port>
      <input_port name="target" type="std::string">the label of the object to grasp (left out: the largest in view)</input_port>
      <input_port name="retries" type="int" default="12">how many times the motion may be repeated after an occlusion</input_port>
    </SubTree>
    <Action ID="AvoidObstacles" />
    <Action ID="ChooseFinalNode">
      <input_port name="mode" type="std::string" default="random">random: any node of the graph; random_candidate: any candidate; feature: the candidate the learned centre feature ranks first; allowed: random, random_candidate, feature</input_port>
    </Action>
    <Action ID="CorrectWithJacobian" />
    <Action ID="ObserveScene" />
    <Action ID="OffsetTarget" />
    <Action ID="PlanPath">
      <input_port name="avoid_target" type="bool" default="false">leave out the non-final edges whose swept hand meets the target; allowed: true, false</input_port>
      <input_port name="avoid_obstacles" type="bool" default="false">leave out the edges whose swept hand meets another object seen at home (beyond the paper); allowed: true, false</input_port>
    </Action>
    <Action ID="Preshape" />
    <Action ID="SelectCandidates" />
    <Action ID="SelectTarget">
      <input_port name="label" type="std::string">the label of the object to reach (left out: the largest object in view); allowed: text (or left out)</input_port>
    </Action>
    <Action ID="WristFromExamples">
      <input_port name="by_shape" type="double" default="0.0">the weight of the distance between major-axis vectors o beside the joints' (0: joints only; beyond the paper); allowed: &gt;= 0</input_port>
    </Action>
  </TreeNodesModel>
</root>
